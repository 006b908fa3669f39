"""Hydrostatic stars of any equation of state, given as a vectorised
``pressure(rho, u) -> (P, c)`` (a barotrope ignores u).

A star of one specific entropy: u follows the adiabat of SPH's energy equation,

    du / drho = P(rho, u) / rho^2,

and the structure is hydrostatic,

    dP/dr = -G m rho / r^2,   dm/dr = 4 pi r^2 rho.

The adiabat is integrated first, in x = ln rho, from the centre (rho_c, u_c)
down to rho_c e^DEPTH and a little up (:class:`Adiabat`); the EOS's
P(rho, u(rho)) at its nodes, as a cubic spline of ln P in x, gives dP/dx
along it (a barotrope is its own adiabat). The structure is then integrated
outward in x, in which the surface (rho -> 0) lies at finite r as x -> -inf,
with q = r^2 and w = m^(2/3), both smooth through the centre:

    dq/dx = -2 (q/w)^(3/2) (dP/dx) / (G rho),   dw/dx = (4 pi / 3) (q/w)^(1/2) rho dq/dx,

from the series ln(rho_c / rho) = a r^2, a = (2 pi / 3) G rho_c^2 / (dP/dx)_c,
m = (4 pi / 3) rho_c r^3 (1 - (3/5) a r^2). For an ideal gas ln P and ln u
are linear in x and the spline is exact. :mod:`parsph.analysis.star_shooting`
finds the centre of a star of given mass and radius (or central temperature).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

PressureFunction = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

#: the model ends at rho = rho_c e^DEPTH (4e-18 rho_c): for an outer layer of index n
#: the radius left out is ~ e^(DEPTH / n) R, below 1e-11 R for n <= 1.5
DEPTH = -40.0
#: the adiabat goes on up to this factor above rho_c: the SPH density of a relaxed
#: star's centre may exceed the model's
ABOVE_CENTRE = 30.0
#: node spacing of the adiabat's table in ln rho, and the structure's step. The nodes
#: lie on one lattice, ln rho = k DS, whatever the centre: a small change of the
#: centre moves no node, so the model changes smoothly with it (shooting needs that)
DS = 0.005
#: ln(rho_c / rho) where the central series hands over to the integration (its error
#: is of the order of its square)
S_START = 1e-9
#: RK4 steps of the structure per node interval (its error falls as their fourth power:
#: 1e-10 in M and R at 4)
SUBSTEPS = 4
#: the adiabat's tolerance (adaptive RK45: a tabulated EOS is only piecewise smooth,
#: and a fifth-order method steps over its nodes' kinks at a fraction of DOP853's cost;
#: the h2_he adiabats keep noise of ~3e-8 from the tables' seams at 1e-10 too, at twice
#: the cost)
ADIABAT_RTOL = 1e-9
#: what an EOS raises beyond its tables (the adiabat ends there)
OFF_TABLE = (RuntimeError, ValueError, FloatingPointError)


class NoModel(ValueError):
    """No hydrostatic model meets the conditions."""


@dataclass(frozen=True)
class StarModel:
    """A hydrostatic profile from the centre (r = 0) to the surface (P the EOS's at
    rho and u), and the adiabat u(rho) of its entropy (rho ascending, beyond the
    centre)."""

    r: np.ndarray
    m: np.ndarray
    rho: np.ndarray
    u: np.ndarray
    P: np.ndarray
    rho_adiabat: np.ndarray
    u_adiabat: np.ndarray

    @property
    def mass(self) -> float:
        return float(self.m[-1])

    @property
    def radius(self) -> float:
        return float(self.r[-1])

    @property
    def rho_c(self) -> float:
        return float(self.rho[0])

    @property
    def u_c(self) -> float:
        return float(self.u[0])

    def radius_of_fraction(self, f: np.ndarray) -> np.ndarray:
        """r(M(<r) / M)."""
        return np.interp(f, self.m / self.m[-1], self.r)

    def rho_at(self, r: np.ndarray) -> np.ndarray:
        return np.exp(np.interp(r, self.r, np.log(self.rho)))

    def u_of_rho(self, rho: np.ndarray) -> np.ndarray:
        """u on the model's adiabat, clamped at the table's ends: ln u linear in ln rho
        between the nodes (exact for an ideal gas; u alone where it is not positive,
        the bookkeeping u of a barotrope)."""
        x = np.log(rho)
        if np.all(self.u_adiabat > 0.0):
            return np.exp(np.interp(x, np.log(self.rho_adiabat), np.log(self.u_adiabat)))
        return np.interp(x, np.log(self.rho_adiabat), self.u_adiabat)


class Adiabat:
    """u and P along one adiabat at the lattice nodes x_k = ln rho_k = k DS, as cubic
    splines of u and ln P in x."""

    def __init__(self, pressure: PressureFunction, x: np.ndarray, u: np.ndarray) -> None:
        from scipy.interpolate import CubicSpline  # here: every run imports this module,
        # and scipy's ODE and spline packages take about half a second to load

        P = pressure(np.exp(x), u)[0]
        if not np.all(P > 0.0):
            raise NoModel("the EOS gives P <= 0 on the adiabat")
        self.pressure, self.x = pressure, x
        self.u = CubicSpline(x, u)
        self.ln_P = CubicSpline(x, np.log(P))

    @classmethod
    def of_eos(cls, pressure: PressureFunction, rho_c: float, u_c: float) -> "Adiabat":
        """The adiabat through (rho_c, u_c): du/dx = P / rho from x_c = ln rho_c down
        past x_c + DEPTH and up to x_c + ln ABOVE_CENTRE, or to where the EOS's
        tables end."""
        from scipy.integrate import solve_ivp

        def rhs(x, y):
            return [float(pressure(np.array([math.exp(x)]), y)[0][0]) * math.exp(-x)]

        def leg(xc: float, end: float, chunk: float) -> tuple[list, list]:
            nodes, values, x0, y0 = [], [], xc, [u_c]
            while abs(x0 - xc) < abs(end - xc) - 1e-12:
                x1 = x0 + math.copysign(min(chunk, abs(end - x0)), end - xc)
                try:  # in chunks: an EOS that ends within one ends the table before it
                    sol = solve_ivp(rhs, (x0, x1), y0, method="RK45", rtol=ADIABAT_RTOL,
                                    atol=1e-300, dense_output=True)
                except OFF_TABLE:
                    if chunk > 1.0:  # find the end to within an e-fold
                        return leg(xc, end, 1.0)
                    break
                if not sol.success:
                    break
                k = np.arange(math.ceil(min(x0, x1) / DS), math.floor(max(x0, x1) / DS) + 1)
                t = [v for v in (k * DS)[:: 1 if x1 > x0 else -1] if v != x0]
                nodes += t
                values += list(sol.sol(np.array(t))[0]) if t else []
                x0, y0 = x1, [float(sol.y[0, -1])]
            return nodes, values

        xc = math.log(rho_c)
        # down in one go (the cold outer layers are on any table), up by halves of e-folds
        x_dn, u_dn = leg(xc, xc + DEPTH - 2.0 * DS, -DEPTH)
        x_up, u_up = leg(xc, xc + math.log(ABOVE_CENTRE), 0.5)
        x, u = np.array(x_dn[::-1] + x_up), np.array(u_dn[::-1] + u_up)
        keep = u > 0.0  # the adiabat of a gas with an energy equation ends at u = 0
        return cls(pressure, x[keep], u[keep])

    @classmethod
    def barotrope(cls, pressure: PressureFunction, rho_lo: float, rho_hi: float) -> "Adiabat":
        """P(rho) of an EOS without energy equation (u is 0 throughout) between the
        densities."""
        k = np.arange(math.floor(math.log(rho_lo) / DS), math.ceil(math.log(rho_hi) / DS) + 1)
        return cls(pressure, k * DS, np.zeros(k.size))

    def structure(self, rho_c: float, G: float, bound: float | None = None) -> StarModel:
        """The model of central density rho_c on this adiabat, out to its surface
        (rho = rho_c e^DEPTH) or to r = ``bound``."""
        xc = math.log(rho_c)
        end = max(xc + DEPTH, self.x[0])
        if not self.x[0] <= xc <= self.x[-1] or end > xc - 1.0:
            raise NoModel(f"rho_c = {rho_c:.6g} lies outside the adiabat's table")
        i0 = int(np.searchsorted(self.x, xc, side="right")) - 1
        x, q, w, n = structure_kernel(np.ascontiguousarray(self.ln_P.c.T), self.x, i0, xc,
                                      G, -1.0 if bound is None else bound * bound, end)
        x, r, m = x[:n], np.sqrt(q[:n]), w[:n] ** 1.5
        u = self.u(x)
        up = self.x[(self.x > xc) & (self.x <= xc + math.log(ABOVE_CENTRE))]
        x_ad = np.concatenate([x[::-1], up])
        return StarModel(r=r, m=m, rho=np.exp(x), u=u, P=self.pressure(np.exp(x), u)[0],
                         rho_adiabat=np.exp(x_ad), u_adiabat=self.u(x_ad))


@njit(cache=True)
def _rhs(coef, xk, i, x, q, w, G):
    """d(q, w)/dx with q = r^2, w = m^(2/3), smooth through the centre (both ~ x_c - x
    there): dq/dx = -2 (q/w)^(3/2) (dP/dx) / (G rho), dw/dx = (4 pi/3) (q/w)^(1/2) rho dq/dx,
    dP/dx from the ln P spline piece i."""
    d = x - xk[i]
    c0, c1, c2, c3 = coef[i, 0], coef[i, 1], coef[i, 2], coef[i, 3]
    dP = math.exp(((c0 * d + c1) * d + c2) * d + c3) * ((3.0 * c0 * d + 2.0 * c1) * d + c2)
    rho = math.exp(x)
    z = q / w
    dq = -2.0 * z * math.sqrt(z) * dP / (G * rho)
    return dq, 4.0 * math.pi / 3.0 * math.sqrt(z) * rho * dq


@njit(cache=True)
def structure_kernel(coef, xk, i0, xc, G, bound2, end):
    """Classical RK4 outward in x = ln rho from the centre x_c (series start at
    x_c - S_START), SUBSTEPS steps per spline piece (the pieces end on the nodes,
    so each step sees one cubic), to ``end`` or until r^2 passes bound2 > 0, where
    the step is cut to the crossing (cubic Hermite of q). Returns x, q, w at the
    centre and at each node, and their count."""
    n_max = i0 + 3
    x, q, w = np.empty(n_max), np.empty(n_max), np.empty(n_max)
    x[0], q[0], w[0] = xc, 0.0, 0.0
    # the series: x_c - x = a r^2, a = (2 pi / 3) G rho_c^2 / (dP/dx)_c,
    # m = (4 pi / 3) rho_c r^3 (1 - (3/5) a r^2)
    dq0, _ = _rhs(coef, xk, i0, xc, 1.0, (4.0 * math.pi / 3.0 * math.exp(xc)) ** (2.0 / 3.0), G)
    q1 = -dq0 * S_START
    m1 = 4.0 * math.pi / 3.0 * math.exp(xc) * q1**1.5 * (1.0 - 0.6 * S_START)
    xs, qs, ws = xc - S_START, q1, m1 ** (2.0 / 3.0)
    i, n = i0, 1
    while i >= 0 and xs > end:
        x1 = max(xk[i], end)
        if x1 >= xs:  # the start lies on the node: the next piece down
            i -= 1
            continue
        h = (x1 - xs) / SUBSTEPS
        for j in range(SUBSTEPS):
            xa = xs + j * h
            k1q, k1w = _rhs(coef, xk, i, xa, qs, ws, G)
            k2q, k2w = _rhs(coef, xk, i, xa + 0.5 * h, qs + 0.5 * h * k1q, ws + 0.5 * h * k1w, G)
            k3q, k3w = _rhs(coef, xk, i, xa + 0.5 * h, qs + 0.5 * h * k2q, ws + 0.5 * h * k2w, G)
            k4q, k4w = _rhs(coef, xk, i, xa + h, qs + h * k3q, ws + h * k3w, G)
            q1 = qs + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
            w1 = ws + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w)
            if bound2 > 0.0 and q1 >= bound2:
                e1q, e1w = _rhs(coef, xk, i, xa + h, q1, w1, G)
                lo, hi = 0.0, 1.0
                for _ in range(60):  # bisection of the Hermite cubic of q for q = bound2
                    t = 0.5 * (lo + hi)
                    if _hermite(qs, q1, k1q * h, e1q * h, t) < bound2:
                        lo = t
                    else:
                        hi = t
                t = 0.5 * (lo + hi)
                x[n], q[n], w[n] = xa + t * h, bound2, _hermite(ws, w1, k1w * h, e1w * h, t)
                return x, q, w, n + 1
            qs, ws = q1, w1
        x[n], q[n], w[n] = x1, qs, ws
        xs, n = x1, n + 1
        i -= 1
    return x, q, w, n


@njit(cache=True)
def _hermite(a, b, da, db, t):
    return ((2.0 * t - 3.0) * t * t + 1.0) * a + ((t - 2.0) * t + 1.0) * t * da + \
        (3.0 - 2.0 * t) * t * t * b + (t - 1.0) * t * t * db
