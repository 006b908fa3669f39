"""Exact solution of the Riemann problem for an ideal gas (Toro 2009, ch. 4).

``RiemannProblem(left, right, gamma).sample(x, t)`` gives density, velocity
and pressure at positions ``x`` (interface at ``x0``) and time ``t``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


@dataclass(frozen=True)
class State:
    rho: float
    u: float
    p: float


class RiemannProblem:
    """Star-region solution and self-similar sampling of one Riemann problem."""

    def __init__(self, left: State, right: State, gamma: float, x0: float = 0.0) -> None:
        self.L, self.R, self.g, self.x0 = left, right, gamma, x0
        self.cL = np.sqrt(gamma * left.p / left.rho)
        self.cR = np.sqrt(gamma * right.p / right.rho)
        if 2.0 * (self.cL + self.cR) / (gamma - 1.0) <= right.u - left.u:
            raise ValueError("the initial states generate a vacuum")
        self.p_star = self._solve_p_star()
        fl = self._f(self.p_star, left, self.cL)
        fr = self._f(self.p_star, right, self.cR)
        self.u_star = 0.5 * (left.u + right.u) + 0.5 * (fr - fl)

    def _f(self, p: float, s: State, c: float) -> float:
        g = self.g
        if p > s.p:  # shock
            a = 2.0 / ((g + 1.0) * s.rho)
            b = (g - 1.0) / (g + 1.0) * s.p
            return (p - s.p) * np.sqrt(a / (p + b))
        return 2.0 * c / (g - 1.0) * ((p / s.p) ** ((g - 1.0) / (2.0 * g)) - 1.0)

    def _solve_p_star(self) -> float:
        def fun(p):
            return self._f(p, self.L, self.cL) + self._f(p, self.R, self.cR) + self.R.u - self.L.u

        lo, hi = 1e-14 * min(self.L.p, self.R.p), 10.0 * max(self.L.p, self.R.p)
        while fun(hi) < 0.0:
            hi *= 10.0
        return brentq(fun, lo, hi, xtol=1e-15, rtol=1e-14, maxiter=500)

    def _side(self, s: State, c: float, sign: float, xi: float) -> tuple[float, float, float]:
        """Sample on the side of the contact; sign = -1 left wave, +1 right wave."""
        g, ps, us = self.g, self.p_star, self.u_star
        if ps > s.p:  # shock
            ratio = ps / s.p
            shock = s.u + sign * c * np.sqrt((g + 1.0) / (2.0 * g) * ratio + (g - 1.0) / (2.0 * g))
            if sign * (xi - shock) > 0.0:
                return s.rho, s.u, s.p
            gm = (g - 1.0) / (g + 1.0)
            return s.rho * (ratio + gm) / (gm * ratio + 1.0), us, ps
        c_star = c * (ps / s.p) ** ((g - 1.0) / (2.0 * g))
        head = s.u + sign * c
        tail = us + sign * c_star
        if sign * (xi - head) > 0.0:
            return s.rho, s.u, s.p
        if sign * (xi - tail) < 0.0:
            return s.rho * (ps / s.p) ** (1.0 / g), us, ps
        # inside the fan
        k = 2.0 / (g + 1.0)
        gm = (g - 1.0) / (g + 1.0)
        u = k * (-sign * c + 0.5 * (g - 1.0) * s.u + xi)
        cf = k * c - sign * gm * (s.u - xi)
        rho = s.rho * (cf / c) ** (2.0 / (g - 1.0))
        return rho, u, s.p * (cf / c) ** (2.0 * g / (g - 1.0))

    def sample(self, x: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Density, velocity and pressure at positions x and time t > 0."""
        x = np.asarray(x, dtype=float)
        rho, u, p = np.empty_like(x), np.empty_like(x), np.empty_like(x)
        for n, xv in enumerate(x.flat):
            xi = (xv - self.x0) / t
            if xi < self.u_star:
                rho.flat[n], u.flat[n], p.flat[n] = self._side(self.L, self.cL, -1.0, xi)
            else:
                rho.flat[n], u.flat[n], p.flat[n] = self._side(self.R, self.cR, 1.0, xi)
        return rho, u, p


def sod(gamma: float = 1.4) -> RiemannProblem:
    """The standard Sod (1978) tube: rho 1 / 0.125, P 1 / 0.1, at rest."""
    return RiemannProblem(State(1.0, 0.0, 1.0), State(0.125, 0.0, 0.1), gamma)
