"""The radial pulsation solver (linear adiabatic wave equation): the closed
form of the homogeneous sphere, and convergence for a polytrope."""
import pytest

from parsph.analysis.pulsation import fundamental_period, fundamental_radial_mode


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_homogeneous_sphere_closed_form(gamma):
    # Sterne (1937): omega^2 = (3 Gamma - 4) G M / R^3 for n = 0
    assert fundamental_radial_mode(0.0, gamma) == pytest.approx(3 * gamma - 4, rel=1e-8)


def test_polytrope_mode_converged_and_scales():
    w2 = fundamental_radial_mode(2.0, 5.0 / 3.0)
    assert fundamental_radial_mode(2.0, 5.0 / 3.0, eps=1e-6) == pytest.approx(w2, rel=1e-7)
    # stiffer gas, higher frequency; period scales as sqrt(R^3 / G M)
    assert fundamental_radial_mode(2.0, 1.8) > w2
    assert fundamental_period(2.0, 5.0 / 3.0, mass=8.0, radius=4.0) == pytest.approx(
        fundamental_period(2.0, 5.0 / 3.0) * (4.0**3 / 8.0) ** 0.5, rel=1e-12)
