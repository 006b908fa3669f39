"""Finding the hydrostatic star of given conditions (:mod:`parsph.analysis.hydrostatic`
integrates one from its centre).

A star with a surface (an EOS with an energy equation: u, P -> 0 as rho -> 0)
is fixed by its central density and entropy. The entropy is labelled by the
centre's theta_c = P_c / rho_c (k T_c / mu m_H for a gas), or by its central
temperature: :func:`star_of_mass` finds the central density of a mass at one
label (a denser centre at the same label makes a lighter star),
:func:`isentropic_star` the label of a radius at that mass (a hotter centre
makes a smaller star), :func:`star_at_temperature` the star of a mass and
central temperature. Each search takes secant steps in the logarithms,
started from the n = 1.5 polytrope of the same mass and radius.

A barotrope with an isothermal piece has no surface (rho ~ r^-2 far out):
:func:`bounded_star` cuts it at the radius R and finds the central density of
the mass inside R, the least condensed such sphere; beyond the maximum of
M(<R) over rho_c (the Bonnor-Ebert mass of an isothermal gas) there is none.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from parsph.analysis.hydrostatic import (DEPTH, OFF_TABLE, Adiabat, NoModel, PressureFunction,
                                         StarModel)

#: how close the shooting brings ln M and ln R to the targets: a tabulated EOS's
#: adiabats carry noise of ~3e-8 (the h2_he tables' seams), which a tighter search
#: would chase
MASS_TOL, RADIUS_TOL = 1e-7, 2e-7
#: most steps of a root search, and its largest step in a logarithm
MAX_SHOTS, MAX_STEP = 60, 3.0


def u_at(f: Callable[[float], float], target: float, u0: float) -> float:
    """The u > 0 where the rising function f(u) equals target, bracketed from u0 in
    e-folds (beyond an EOS's tables f counts as too high)."""
    def g(lu):
        try:
            return f(math.exp(lu)) - target
        except OFF_TABLE:
            return math.inf

    lo = hi = math.log(u0)
    while g(lo) > 0.0:
        lo -= 1.0
    while g(hi) < 0.0:
        hi += 1.0
    return math.exp(brentq(g, lo, hi, xtol=1e-14, rtol=1e-15))


def theta_labels(pressure: PressureFunction) -> Callable[[float, float], float]:
    """u(rho_c, theta_c) with P(rho_c, u) / rho_c = theta_c: the centre at a label."""
    def u_c(rho_c: float, theta_c: float) -> float:
        f = lambda u: float(pressure(np.array([rho_c]), np.array([u]))[0][0]) / rho_c  # noqa
        return u_at(f, theta_c, 1.5 * theta_c)  # an ideal gas of gamma 5/3 to start
    return u_c


def temperature_labels(temperature: PressureFunction) -> Callable[[float, float], float]:
    """u(rho_c, T_c) with ``temperature(rho, u)`` = T_c: the centre at a temperature."""
    def u_c(rho_c: float, T_c: float) -> float:
        return u_at(lambda u: float(temperature(np.array([rho_c]), np.array([u]))[0]), T_c, 1.0)
    return u_c


def polytrope_centre(mass: float, radius: float, G: float) -> tuple[float, float]:
    """rho_c and theta_c = P_c / rho_c of the n = 1.5 polytrope of this mass and radius."""
    from parsph.analysis.lane_emden import solve

    _, rho_c, K = solve(1.5).scaled(mass, radius, G)
    return rho_c, K * rho_c ** (2.0 / 3.0)


def polytrope_density(mass: float, theta_c: float, G: float) -> float:
    """rho_c of the n = 1.5 polytrope of this mass and theta_c (M ~ theta_c^(3/2) rho_c^(-1/2))."""
    rho_1, theta_1 = polytrope_centre(mass, 1.0, G)
    return rho_1 * (theta_c / theta_1) ** 3


def star_of_mass(pressure: PressureFunction, centre: Callable[[float, float], float],
                 label: float, mass: float, G: float, rho_guess: float) -> StarModel:
    """The isentropic star of this mass whose centre has u = centre(rho_c, label):
    secant steps in ln rho_c from ``rho_guess`` (a denser centre at the same label
    makes a lighter star: d ln M / d ln rho_c = -1/2 for a polytrope of n = 1.5)."""
    found = {}

    def miss(x):
        rho_c = math.exp(x)
        found[x] = Adiabat.of_eos(pressure, rho_c, centre(rho_c, label)).structure(rho_c, G)
        return math.log(found[x].mass / mass)

    return found[_root(miss, math.log(rho_guess), MASS_TOL / 2.0, -0.5,
                       f"no isentropic star of mass {mass:.6g} at central label {label:.6g}")]


def star_at_temperature(pressure: PressureFunction, temperature: PressureFunction,
                        mass: float, T_c: float, G: float) -> StarModel:
    """The isentropic star of this mass and central temperature, ``temperature(rho, u)
    -> T`` (the radius follows), started from the n = 1.5 polytrope of the theta_c
    the EOS has at T_c."""
    centre, rho = temperature_labels(temperature), 1.0
    for _ in range(3):  # theta(rho, T_c) depends on rho only through ionisation
        u = centre(rho, T_c)
        rho = polytrope_density(mass, float(pressure(np.array([rho]), np.array([u]))[0][0]) / rho,
                                G)
    return star_of_mass(pressure, centre, T_c, mass, G, rho)


def isentropic_star(pressure: PressureFunction, mass: float, radius: float,
                    G: float) -> StarModel:
    """The isentropic star of this mass and radius: secant steps in ln theta_c,
    theta_c = P_c / rho_c, each star of the mass from :func:`star_of_mass`, all
    started from the n = 1.5 polytrope of this mass and radius (R ~ 1 / theta_c
    at a fixed mass, rho_c ~ theta_c^3)."""
    rho_c, theta_c = polytrope_centre(mass, radius, G)
    centre, found, last = theta_labels(pressure), {}, []

    def miss(x):
        guess = rho_c if not last else last[-1][1] * math.exp(3.0 * (x - last[-1][0]))
        found[x] = star_of_mass(pressure, centre, math.exp(x), mass, G, guess)
        last.append((x, found[x].rho_c))
        return math.log(found[x].radius / radius)

    return found[_root(miss, math.log(theta_c), RADIUS_TOL, -1.0,
                       f"no isentropic star of mass {mass:.6g} and radius {radius:.6g}")]


def bounded_star(pressure: PressureFunction, mass: float, radius: float, G: float) -> StarModel:
    """The barotropic sphere of this mass within this radius: rho_c rises from the
    mean density (where M(<R) < M: the density falls outward) in steps of e^0.5
    until M(<R) reaches the mass (then Brent's method); if M(<R) turns down first,
    there is none."""
    rho_mean = 3.0 * mass / (4.0 * math.pi * radius**3)
    span = 16.0  # central densities up to e^16 rho_mean, each with DEPTH e-folds below
    adiabat = Adiabat.barotrope(pressure, rho_mean * math.exp(DEPTH - 1.0),
                                rho_mean * math.exp(span))

    def inside(x):
        return math.log(adiabat.structure(math.exp(x) * rho_mean, G, bound=radius).m[-1] / mass)

    x, f = 0.0, inside(0.0)
    while f < 0.0:
        f1 = inside(x + 0.5) if x + 0.5 <= span else -math.inf
        if f1 < f:  # past the top of M(<R): is it above the mass?
            top = minimize_scalar(lambda y: -inside(y), bounds=(max(x - 0.5, 0.0), x + 0.5),
                                  method="bounded", options={"xatol": 1e-10})
            if -top.fun < 0.0:
                raise NoModel(f"no hydrostatic sphere of mass {mass:.6g} within radius "
                              f"{radius:.6g}: the most this EOS holds there is "
                              f"{mass * math.exp(max(f, -top.fun)):.6g} (or its centre lies "
                              f"beyond e^{span:g} times the mean density)")
            x = brentq(inside, max(x - 0.5, 0.0), top.x, xtol=1e-13, rtol=1e-15)
            break
        x, f = x + 0.5, f1
    else:
        if x > 0.0:
            x = brentq(inside, x - 0.5, x, xtol=1e-13, rtol=1e-15)
    return adiabat.structure(math.exp(x) * rho_mean, G, bound=radius)


def _root(miss: Callable[[float], float], x: float, tol: float, slope: float,
          what: str) -> float:
    """x with |miss(x)| < tol for a monotone miss of about this slope: secant steps
    of at most MAX_STEP (the slope's sign is kept), bisection once the root is
    bracketed and a step would leave the bracket; a step to where no model exists
    is halved back."""
    f, prev, lo, hi, rising = miss(x), None, -math.inf, math.inf, slope > 0.0
    for _ in range(MAX_SHOTS):
        if abs(f) < tol:
            return x
        if (f < 0.0) == rising:  # the root lies above x
            lo = max(lo, x)
        else:
            hi = min(hi, x)
        if prev and f != prev[1] and ((f - prev[1]) / (x - prev[0]) > 0.0) == rising:
            slope = (f - prev[1]) / (x - prev[0])
        new = x + max(-MAX_STEP, min(MAX_STEP, -f / slope))
        if not lo < new < hi:
            new = 0.5 * (lo + hi)
        for _ in range(8):
            try:
                f_new = miss(new)
                break
            except NoModel:
                new = 0.5 * (x + new)
        else:
            raise NoModel(what)
        if new == x:
            break
        prev, x, f = (x, f), new, f_new
    raise NoModel(what)
