"""Sedov-Taylor point explosion in a uniform cold medium (planar, cylindrical,
spherical: nu = 1, 2, 3).

The shock radius is R(t) = xi0 (E t^2 / rho0)^(1/(nu+2)). The similarity
variables u = (r/t) V, rho = rho0 G, p = rho0 (r/t)^2 P obey three ODEs in
ln(xi), xi = r/R, which we integrate from the strong-shock jump at xi = 1
inwards; xi0 follows from the energy integral
E = rho0 R^(nu+2) / t^2 * A_nu * int_0^1 (G V^2 / 2 + P / (gamma - 1)) xi^(nu+1) dxi.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp

AREA = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}


def _rhs(lnxi, y, gamma, nu, delta):
    V, lnG, lnP = y
    a = V - delta
    pg = math.exp(min(lnP - lnG, 600.0))  # P / G: diverges (slowly in ln xi) at the centre
    # (1) a g + v = -nu V;  (2) a v + pg p = V - V^2 - 2 pg;  (3) a (p - gamma g) = 2 - 2V
    rhs = V - V * V - 2.0 * pg + nu * V * a - pg * (2.0 - 2.0 * V) / a
    g = rhs / (gamma * pg - a * a)
    v = -nu * V - a * g
    p = gamma * g + (2.0 - 2.0 * V) / a
    return [v, g, p]


@lru_cache(maxsize=32)
def _profile(gamma: float, nu: int):
    delta = 2.0 / (nu + 2.0)
    y0 = [2.0 * delta / (gamma + 1.0), math.log((gamma + 1.0) / (gamma - 1.0)),
          math.log(2.0 * delta * delta / (gamma + 1.0))]
    lnxi = np.linspace(0.0, math.log(1e-4), 4001)
    sol = solve_ivp(_rhs, (0.0, lnxi[-1]), y0, t_eval=lnxi, args=(gamma, nu, delta),
                    rtol=1e-10, atol=1e-12, method="Radau")
    xi = np.exp(sol.t)[::-1]
    V, G, P = sol.y[0][::-1], np.exp(sol.y[1])[::-1], np.exp(sol.y[2])[::-1]
    integrand = (0.5 * G * V * V + P / (gamma - 1.0)) * xi ** (nu + 1)
    integral = np.trapezoid(integrand, xi) if hasattr(np, "trapezoid") else np.trapz(integrand, xi)
    xi0 = (AREA[nu] * integral) ** (-1.0 / (nu + 2.0))
    return xi, V, G, P, xi0


def sedov_xi0(gamma: float, nu: int = 3) -> float:
    """The dimensionless constant of R = xi0 (E t^2 / rho0)^(1/(nu+2))."""
    return _profile(float(gamma), int(nu))[4]


def shock_radius(t: float, energy: float, rho0: float, gamma: float, nu: int = 3) -> float:
    return sedov_xi0(gamma, nu) * (energy * t * t / rho0) ** (1.0 / (nu + 2.0))


def sedov_profile(r: np.ndarray, t: float, energy: float, rho0: float, gamma: float, nu: int = 3):
    """Density, radial velocity and pressure at radii r (zero-pressure medium outside)."""
    xi, V, G, P, _ = _profile(float(gamma), int(nu))
    R = shock_radius(t, energy, rho0, gamma, nu)
    s = np.asarray(r, dtype=float) / R
    inside = s < 1.0
    rho = np.where(inside, rho0 * np.interp(s, xi, G), rho0)
    vel = np.where(inside, (np.asarray(r) / t) * np.interp(s, xi, V), 0.0)
    prs = np.where(inside, rho0 * (np.asarray(r) / t) ** 2 * np.interp(s, xi, P), 0.0)
    return rho, vel, prs
