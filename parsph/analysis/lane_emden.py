"""Lane-Emden equation  (1/xi^2) d/dxi (xi^2 dtheta/dxi) = -theta^n.

Analytic solutions for n = 0, 1, 5; any other n is integrated numerically
(series start near the centre, then an adaptive ODE solver to the first zero).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp


def analytic(n: float, xi: np.ndarray) -> np.ndarray:
    """theta(xi) for n = 0, 1, 5."""
    xi = np.asarray(xi, dtype=float)
    if n == 0:
        return 1.0 - xi**2 / 6.0
    if n == 1:
        return np.where(xi > 0, np.sin(xi) / np.where(xi > 0, xi, 1.0), 1.0)
    if n == 5:
        return 1.0 / np.sqrt(1.0 + xi**2 / 3.0)
    raise ValueError("analytic Lane-Emden solutions exist for n = 0, 1, 5 only")


@dataclass(frozen=True)
class LaneEmden:
    n: float
    xi: np.ndarray  # from 0 to the first zero xi1
    theta: np.ndarray
    dtheta: np.ndarray

    @property
    def xi1(self) -> float:
        return float(self.xi[-1])

    @property
    def dtheta1(self) -> float:
        """theta'(xi1), negative."""
        return float(self.dtheta[-1])

    def mass_fraction(self, xi: np.ndarray) -> np.ndarray:
        """M(<xi) / M = xi^2 theta'(xi) / (xi1^2 theta'(xi1))."""
        return np.interp(xi, self.xi, self.xi**2 * self.dtheta) / (self.xi1**2 * self.dtheta1)

    def scaled(self, mass: float = 1.0, radius: float = 1.0, G: float = 1.0):
        """(alpha, rho_c, K) of the polytrope of this mass and radius."""
        alpha = radius / self.xi1
        rho_c = mass / (4.0 * math.pi * alpha**3 * self.xi1**2 * abs(self.dtheta1))
        K = 4.0 * math.pi * G * alpha**2 * rho_c ** (1.0 - 1.0 / self.n) / (self.n + 1.0)
        return alpha, rho_c, K


@lru_cache(maxsize=16)
def _integrate(n: float, end: float):
    """The dense solution from the series start to the first zero (or ``end``)."""
    x0 = 1e-6  # series: theta = 1 - x^2/6 + n x^4/120
    y0 = [1.0 - x0**2 / 6.0 + n * x0**4 / 120.0, -x0 / 3.0 + n * x0**3 / 30.0]

    def rhs(x, y):
        th = max(y[0], 0.0)
        return [y[1], -(th**n) - 2.0 * y[1] / x]

    def surface(x, y):
        return y[0]

    surface.terminal = True
    surface.direction = -1
    return x0, solve_ivp(rhs, (x0, end), y0, events=surface, rtol=1e-12, atol=1e-14,
                         dense_output=True, method="DOP853")


@lru_cache(maxsize=16)
def solve(n: float, points: int = 4001, xi_max: float | None = None) -> LaneEmden:
    """theta, theta' on a grid from 0 to the first zero, or to ``xi_max`` (which
    n >= 5, with no zero, needs; then ``xi1`` is just the end of the grid)."""
    if n >= 5 and xi_max is None:
        raise ValueError("polytropes with n >= 5 have infinite radius: give xi_max")
    end = 50.0 if xi_max is None else xi_max
    x0, sol = _integrate(n, end)
    zero = sol.t_events[0].size > 0
    if not zero and xi_max is None:
        raise ValueError(f"theta has no zero below xi = {end:g} for n = {n:g}")
    xi1 = float(sol.t_events[0][0]) if zero else end
    xi = np.concatenate([[0.0], np.linspace(x0, xi1, points - 1)])
    y = sol.sol(xi[1:])
    theta = np.concatenate([[1.0], y[0]])
    dtheta = np.concatenate([[0.0], y[1]])
    if zero:
        theta[-1] = 0.0
    return LaneEmden(n, xi, theta, dtheta)


def theta_at(n: float, xi: np.ndarray) -> np.ndarray:
    """theta(xi) for 0 <= xi <= xi1 from the integration's dense output, not the grid
    (no interpolation error: a reference for other solvers)."""
    x0, sol = _integrate(n, 50.0)
    xi = np.asarray(xi, dtype=float)
    series = 1.0 - xi**2 / 6.0 + n * xi**4 / 120.0
    return np.where(xi < x0, series, sol.sol(np.clip(xi, x0, sol.t[-1]))[0])
