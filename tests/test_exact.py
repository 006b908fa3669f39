"""The exact solutions against published values."""
import numpy as np
import pytest

from parsph.analysis.riemann import RiemannProblem, State, sod
from parsph.analysis.sedov import sedov_profile, sedov_xi0, shock_radius


def test_sod_star_state_toro():
    # Toro (2009) table 4.2, test 1: p* = 0.30313, u* = 0.92745
    r = sod(1.4)
    assert r.p_star == pytest.approx(0.30313, abs=1e-5)
    assert r.u_star == pytest.approx(0.92745, abs=1e-5)


def test_riemann_two_shocks_toro_test5():
    # Toro test 5: p* = 1691.64, u* = 8.68975
    r = RiemannProblem(State(5.99924, 19.5975, 460.894), State(5.99242, -6.19633, 46.0950), 1.4)
    assert r.p_star == pytest.approx(1691.64, rel=1e-5)
    assert r.u_star == pytest.approx(8.68975, rel=1e-5)


def test_riemann_sampling_is_consistent():
    r = sod(1.4)
    rho, u, p = r.sample(np.array([-0.4, 0.1, 0.25, 0.45]), 0.2)
    assert rho[0] == 1.0 and p[0] == 1.0 and u[0] == 0.0  # undisturbed left
    assert rho[1] == pytest.approx(0.42632, abs=1e-5)  # between fan and contact
    assert rho[2] == pytest.approx(0.26557, abs=1e-5)  # between contact and shock
    assert rho[3] == 0.125 and p[3] == pytest.approx(0.1)


@pytest.mark.parametrize("gamma,nu,xi0", [(5 / 3, 3, 1.15167), (1.4, 3, 1.03277)])
def test_sedov_constant(gamma, nu, xi0):
    # Kamm & Timmes (2007); the 3D gamma = 5/3 value 1.15167 is the standard one
    assert sedov_xi0(gamma, nu) == pytest.approx(xi0, abs=2e-5)


def test_sedov_profile_energy_and_jump():
    g, t = 5 / 3, 0.05
    R = shock_radius(t, 1.0, 1.0, g)
    r = np.linspace(1e-4, R * (1 - 1e-9), 20001)
    rho, v, p = sedov_profile(r, t, 1.0, 1.0, g)
    energy = np.trapezoid(4 * np.pi * r**2 * (0.5 * rho * v**2 + p / (g - 1)), r)
    assert energy == pytest.approx(1.0, rel=2e-3)
    assert rho[-1] == pytest.approx((g + 1) / (g - 1), rel=1e-3)  # strong-shock compression 4
