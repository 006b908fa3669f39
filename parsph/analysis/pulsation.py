"""Radial adiabatic pulsation of a polytrope: the linear adiabatic wave
equation (LAWE) for the relative displacement x = dr / r,

    x'' + (4 / r - g rho / P) x' + rho / (Gamma P) (omega^2 + (4 - 3 Gamma) g / r) x = 0,

with g = G M(r) / r^2, regular at the centre (x' = 0) and at the surface,
where P -> 0 and regularity needs g x' = (omega^2 + (4 - 3 Gamma) g / r) x / Gamma.
In Lane-Emden variables (r = alpha xi, rho = rho_c theta^n, P = K rho_c^(1+1/n)
theta^(n+1), g rho / P = -(n + 1) theta' / (alpha theta)) and with omega in
units of sqrt(G M / R^3) the equation is integrated from the centre and the
surface condition is solved for omega^2 by root finding. The homogeneous
sphere (n = 0) has the closed form omega^2 = 3 Gamma - 4 (Sterne 1937), which
the tests use as the check of this solver.
"""
from __future__ import annotations

import math

from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from parsph.analysis.lane_emden import solve


def _surface_mismatch(w2: float, n: float, gamma: float, eps: float) -> float:
    """Residual theta' x' + (lam + (4 - 3 Gamma) q) x / Gamma of the surface
    condition at xi1 (1 - eps) for the centre-regular solution of a trial
    omega^2 = w2 (units G M / R^3); lam = omega^2 / (4 pi G rho_c) and
    q = g / (4 pi G rho_c r) = -theta' / xi. Lane-Emden and the wave equation
    are integrated together, so no interpolation of theta enters."""
    le = solve(n)
    lam = w2 * abs(le.dtheta1) / le.xi1  # G M / R^3 = 4 pi G rho_c |theta'_1| / xi1

    def rhs(xi, y):
        th, dth, x, dx = y
        th_n = max(th, 0.0) ** n
        th = max(th, 1e-300)
        a = 4.0 / xi + (n + 1.0) * dth / th
        b = (n + 1.0) * (lam + (4.0 - 3.0 * gamma) * (-dth / xi)) / (gamma * th)
        return [dth, -th_n - 2.0 * dth / xi, dx, -a * dx - b * x]

    x0 = 1e-4  # series at the centre: theta = 1 - xi^2/6 + n xi^4/120, x = 1 - c xi^2
    c = (n + 1.0) * (lam + (4.0 - 3.0 * gamma) / 3.0) / (10.0 * gamma)
    y0 = [1.0 - x0**2 / 6.0 + n * x0**4 / 120.0, -x0 / 3.0 + n * x0**3 / 30.0,
          1.0 - c * x0**2, -2.0 * c * x0]
    end = le.xi1 * (1.0 - eps)
    sol = solve_ivp(rhs, (x0, end), y0, rtol=1e-10, atol=1e-13, method="DOP853")
    _, dth, x, dx = sol.y[:, -1]
    return dth * dx + (lam + (4.0 - 3.0 * gamma) * (-dth / end)) * x / gamma


def fundamental_radial_mode(n: float, gamma: float, eps: float = 1e-5) -> float:
    """omega^2 of the fundamental radial mode, in units of G M / R^3: the first
    sign change of the surface residual going up from omega^2 = 0.01, then Brent."""
    step = 0.25
    a, fa = 0.01, _surface_mismatch(0.01, n, gamma, eps)
    while a < 60.0:
        b = a + step
        fb = _surface_mismatch(b, n, gamma, eps)
        if fa * fb < 0:
            return brentq(_surface_mismatch, a, b, args=(n, gamma, eps), xtol=1e-12)
        a, fa = b, fb
    raise ValueError(f"no radial mode with omega^2 < 60 G M / R^3 for n = {n}, Gamma = {gamma}")


def fundamental_period(n: float, gamma: float, mass: float = 1.0, radius: float = 1.0,
                       G: float = 1.0) -> float:
    """Period 2 pi / omega of the fundamental radial mode."""
    return 2.0 * math.pi / math.sqrt(fundamental_radial_mode(n, gamma) * G * mass / radius**3)
