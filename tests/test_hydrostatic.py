"""The hydrostatic star solver (parsph.analysis.hydrostatic, star_shooting) on its
own: an ideal-gas isentrope is the n = 1.5 Lane-Emden polytrope, a bounded
isothermal sphere the isothermal Lane-Emden solution, and an h2_he star is
hydrostatic in the EOS's own pressure, with the mass and radius asked for."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from parsph.analysis.hydrostatic import Adiabat, NoModel
from parsph.analysis.lane_emden import solve, theta_at
from parsph.analysis.star_shooting import bounded_star, isentropic_star, star_at_temperature
from parsph.physics.eos import pressure_ideal, pressure_isothermal


def ideal(rho, u):
    return pressure_ideal(rho, u, 5.0 / 3.0)


def hydrostatic_residual(model, G):
    """max |P(r) - P(r_1) - integral of dP/dr = -G m rho / r^2| / P_c over the model's
    nodes (from its first node off the centre), with splines in x = ln rho of
    q = r^2 and w = m^(2/3) (smooth there): G m rho / r^2 dr/dx = G (w/q)^1.5 rho q'/2."""
    t = -np.log(model.rho[2:] / model.rho_c)
    q = CubicSpline(t, model.r[2:] ** 2)
    w = CubicSpline(t, model.m[2:] ** (2.0 / 3.0))
    rho = model.rho_c * np.exp(-t)
    pull = CubicSpline(t, G * (w(t) / q(t)) ** 1.5 * rho * q(t, 1) / 2.0).antiderivative()
    P = model.P[2:]
    return np.max(np.abs(P - P[0] + pull(t) - pull(t[0]))) / model.P[0]


@pytest.mark.parametrize("mass,radius,G", [(1.0, 1.0, 1.0), (3.0, 0.2, 0.5)])
def test_ideal_isentrope_is_the_n15_polytrope(mass, radius, G):
    le = solve(1.5)
    alpha, rho_c, K = le.scaled(mass, radius, G)
    star = isentropic_star(ideal, mass, radius, G)
    assert star.mass == pytest.approx(mass, rel=1e-7)
    assert star.radius == pytest.approx(radius, rel=1e-6)
    assert star.rho_c == pytest.approx(rho_c, rel=1e-6)
    assert (2.0 / 3.0) * star.u_c / star.rho_c ** (2.0 / 3.0) == pytest.approx(K, rel=1e-6)
    # the profile at every node: rho / rho_c = theta(r / alpha)^1.5
    exact = np.maximum(theta_at(1.5, star.r / alpha), 0.0) ** 1.5
    assert np.max(np.abs(star.rho / star.rho_c - exact)) < 1e-6
    # and P = K rho^(5/3) along it: the adiabat of the ideal gas
    assert np.max(np.abs(star.P / (K * star.rho ** (5.0 / 3.0)) - 1.0)) < 1e-6
    assert hydrostatic_residual(star, G) < 1e-8


def test_integration_from_the_lane_emden_centre():
    """Forward, without shooting: the centre of the M = R = G = 1 polytrope gives
    its mass and radius to 1e-9 (RK4, four steps per node of 0.005 in ln rho)."""
    _, rho_c, K = solve(1.5).scaled(1.0, 1.0, 1.0)
    star = Adiabat.of_eos(ideal, rho_c, 1.5 * K * rho_c ** (2.0 / 3.0)).structure(rho_c, 1.0)
    assert abs(star.mass - 1.0) < 1e-9
    assert abs(star.radius - 1.0) < 1e-9
    # the adiabat beyond the centre, for relaxed stars denser than the model
    rho = np.array([0.5, 2.0, 10.0]) * rho_c
    assert np.allclose(star.u_of_rho(rho), 1.5 * K * rho ** (2.0 / 3.0), rtol=1e-9, atol=0.0)


def isothermal_lane_emden():
    """psi(xi) of the isothermal sphere, psi'' + 2 psi' / xi = e^-psi, rho = rho_c e^-psi."""
    x0 = 1e-6
    return solve_ivp(lambda x, y: [y[1], math.exp(-y[0]) - 2.0 * y[1] / x], (x0, 60.0),
                     [x0**2 / 6.0, x0 / 3.0], rtol=1e-12, atol=1e-14, dense_output=True,
                     method="DOP853")


def test_bounded_isothermal_sphere():
    """cs = G = M = R = 1: the least condensed isothermal sphere of mass 1 inside
    radius 1 is the isothermal Lane-Emden solution with m(xi_R) = xi_R psi'(xi_R) = 1,
    xi = r sqrt(4 pi G rho_c) / cs."""
    iso = isothermal_lane_emden()
    star = bounded_star(lambda rho, u: pressure_isothermal(rho, 1.0), 1.0, 1.0, 1.0)
    assert star.radius == 1.0
    assert star.mass == pytest.approx(1.0, rel=1e-9)
    xi_R = math.sqrt(4.0 * math.pi * star.rho_c)
    assert xi_R * iso.sol(xi_R)[1] == pytest.approx(1.0, rel=1e-6)
    xi = star.r[1:] * xi_R
    assert np.max(np.abs(star.rho[1:] / star.rho_c - np.exp(-iso.sol(xi)[0]))) < 1e-6


def test_bounded_isothermal_sphere_holds_at_most_2_52_cs2_R_over_G():
    """M(<R) = (cs^2 R / G) xi psi'(xi) is largest, 2.5185..., at xi = 9.0 (rho_c /
    rho_R = 22): a larger mass has no hydrostatic sphere within R."""
    iso = isothermal_lane_emden()
    xi = np.linspace(5.0, 14.0, 9001)
    top = np.max(xi * iso.sol(xi)[1])
    assert top == pytest.approx(2.5185, abs=1e-3)
    baro = lambda rho, u: pressure_isothermal(rho, 1.0)  # noqa: E731
    assert bounded_star(baro, 0.999 * top, 1.0, 1.0).mass == pytest.approx(0.999 * top, rel=1e-9)
    with pytest.raises(NoModel, match="the most this EOS holds there is 2.51"):
        bounded_star(baro, 1.001 * top, 1.0, 1.0)


@pytest.fixture(scope="module")
def h2_he_protostar():
    """1 Msun of h2_he gas (X = 0.7, Y = 0.28, T_diss = 2000 K) in msun/au units, R = 0.5 au."""
    from parsph.physics.h2_he import h2_he_table, pressure_h2_he, temperature_h2_he
    from parsph.units import AU, MSUN, Units

    units = Units.from_cgs(MSUN, AU)
    kw = dict(u_to_cgs=units.energy_per_mass_cgs, rho_to_cgs=MSUN / AU**3)
    table = h2_he_table(0.7, 0.28, 2000.0)
    pressure = lambda rho, u: pressure_h2_he(rho, u, table, **kw)  # noqa: E731
    temperature = lambda rho, u: temperature_h2_he(rho, u, table, **kw)[0]  # noqa: E731
    return pressure, temperature, isentropic_star(pressure, 1.0, 0.5, 1.0)


def test_h2_he_star_is_hydrostatic_with_its_mass_and_radius(h2_he_protostar):
    pressure, _, star = h2_he_protostar
    assert star.mass == pytest.approx(1.0, rel=1e-6)
    assert star.radius == pytest.approx(0.5, rel=1e-6)
    assert hydrostatic_residual(star, 1.0) < 1e-6
    # isentropic: u - u_c = integral of P / rho^2 drho along the profile
    x = np.log(star.rho[1:])
    integrand = CubicSpline(x[::-1], (star.P[1:] / star.rho[1:])[::-1]).antiderivative()
    assert np.max(np.abs(star.u[1:] - star.u_c - (integrand(x) - integrand(np.log(star.rho_c))))
                  / star.u_c) < 1e-6
    assert np.array_equal(star.P, pressure(star.rho, star.u)[0])


def test_h2_he_star_of_a_central_temperature(h2_he_protostar):
    """The star of the same mass at the first one's central temperature is the same star."""
    pressure, temperature, star = h2_he_protostar
    T_c = float(temperature(star.rho[:1], star.u[:1])[0])
    again = star_at_temperature(pressure, temperature, 1.0, T_c, 1.0)
    assert float(temperature(again.rho[:1], again.u[:1])[0]) == pytest.approx(T_c, rel=1e-9)
    assert again.mass == pytest.approx(1.0, rel=1e-6)
    assert again.radius == pytest.approx(0.5, rel=1e-5)
