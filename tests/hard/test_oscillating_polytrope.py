"""The catalogue's oscillating polytrope: a relaxed, stably stratified n = 2
star (gamma = 5/3, no viscosity) given a homologous radial velocity rings in
its fundamental radial mode at the period of the linear adiabatic wave
equation (parsph.analysis.pulsation).

Measured (2,000 particles, a damped sine fitted to I(t) = sum m r^2 over
5 periods, `parsph run oscillating_polytrope`): period 3.257 against 3.141
(+3.7%, softened gravity at this resolution), amplitude 0.048 of I, kept per
period 0.981; with the iterative h 3.265 and 0.967 (it damps 1.7x faster).
Over the test's 3 periods: 3.259, 0.979."""
import numpy as np
import pytest
from scipy.optimize import curve_fit

from parsph.analysis.pulsation import fundamental_period
from parsph.io.snapshot import read_snapshot

pytestmark = pytest.mark.hard


def moment_of_inertia(path) -> tuple[float, float]:
    d = read_snapshot(path)
    x, m = d["Coordinates"], d["Masses"]
    c = (m[:, None] * x).sum(0) / m.sum()
    return d["Time"], float(np.sum(m * np.sum((x - c) ** 2, axis=1)))


def test_breathing_mode_period_and_amplitude(run, tmp_path):
    run("oscillating_polytrope", ["run.t_end=10"])
    t, I = np.array([moment_of_inertia(p) for p in sorted(tmp_path.glob("snap_*.h5"))]).T
    y = I / I[0] - 1.0
    exact = fundamental_period(2.0, 5.0 / 3.0)
    # a damped sine on a slowly drifting mean, least squares from the LAWE period
    def model(t, a, omega, phase, decay, c0, c1):
        return a * np.exp(-decay * t) * np.sin(omega * t + phase) + c0 + c1 * t

    (a, omega, _, decay, _, _), _ = curve_fit(model, t, y, p0=[0.05, 2 * np.pi / exact, 0.0,
                                                              0.0, 0.0, 0.0])
    period = 2 * np.pi / omega
    kept = np.exp(-decay * exact)
    print(f"period {period:.4f} (LAWE {exact:.4f}); amplitude {abs(a):.4f}, kept per period "
          f"{kept:.3f}")
    assert period == pytest.approx(exact, rel=0.05)
    assert 0.04 < abs(a) < 0.07  # the 5% velocity kick gives a ~5% swing of I
    assert kept > 0.85  # no viscosity: the mode rings on
