"""Noh implosion in 3D (catalogue scene ``noh``, 20,000 particles, t = 0.6):
the post-shock density within 10% of the exact 64, with the velocity
reconstruction in the viscosity ([viscosity] reconstruct = true) and the
artificial conductivity ([conductivity] alpha_u = 1) that the scene sets.

Standard SPH (alpha = 1, beta = 2, neither option) stays at 36 of 64: its
viscosity heats the cold infall before the shock (the converging flow makes
every pair approach) and the centre (wall heating); docs/validation.md has
the profiles of each variant. Checked: finite, u > 0; no particle passes
through the centre (every particle inside 0.2 r_s has slowed to
|v_r| < 0.1 v_0); the shocked gas is at rest; the mean post-shock density
over 0.5-0.9 r_s and over 0.7-1.0 r_s within 10% of 64, and over 0.2-0.5 r_s
within 15% (nearer the centre, where the wall heating is); the infall ahead
of the shock stays cold; the shock ends within 1.15 r_s.

Measured at 20,000 particles (one core, 55 s, 314 steps): mean density 58.9
over 0.5-0.9 r_s, 59.4 over 0.7-1.0 r_s, 58.5 over 0.2-0.5 r_s, 54.6 inside
0.2 r_s; |v_r| < 0.042 v_0 inside 0.2 r_s, mean |v_r| 0.076 v_0 over
0.7-1.0 r_s; u = 1.0e-3 at 1.5-3 r_s (standard SPH: 0.028); shock edge
1.053 r_s."""
import numpy as np
import pytest

from parsph.analysis.noh import shock_radius

pytestmark = pytest.mark.hard


def test_noh_implosion_within_ten_percent(run):
    sim = run("noh", ["run.output_every=0", "run.snapshots=false"])
    s = sim.store
    assert np.all(np.isfinite(s["u"])) and s["u"].min() > 0
    r = np.linalg.norm(s["pos"], axis=1)
    vr = np.sum(s["pos"] * s["vel"], axis=1) / np.maximum(r, 1e-12)
    rs = shock_radius(sim.t)

    def shell(a, b):
        return (r > a * rs) & (r < b * rs)

    centre = r < 0.2 * rs
    outer = shell(0.7, 1.0)
    # the shock: where the infall drops below half of v0, outside the post-shock gas
    shocked = (r > 0.5 * rs) & (vr > -0.5)
    r_shock = np.percentile(r[shocked], 99)
    rho = {k: s["rho"][shell(a, b)].mean() for k, (a, b) in
           {"0.5-0.9": (0.5, 0.9), "0.7-1.0": (0.7, 1.0), "0.2-0.5": (0.2, 0.5)}.items()}
    u_pre = s["u"][shell(1.5, 3.0)].mean()
    print(f"Noh 20k t={sim.t}: post-shock rho {rho} (exact 64), centre "
          f"{s['rho'][centre].mean():.1f}, |v_r| centre max {np.abs(vr[centre]).max():.3f}, "
          f"outer mean |v_r| {np.abs(vr[outer]).mean():.3f}, pre-shock u {u_pre:.2e}, "
          f"shock at {r_shock / rs:.3f} r_s")
    # no penetration: the centre has stopped
    assert centre.sum() > 0 and np.abs(vr[centre]).max() < 0.1
    assert np.abs(vr[outer]).mean() < 0.1  # measured 0.076: some post-shock noise
    assert abs(rho["0.5-0.9"] - 64) < 0.1 * 64  # measured 58.9
    assert abs(rho["0.7-1.0"] - 64) < 0.1 * 64  # measured 59.4
    assert abs(rho["0.2-0.5"] - 64) < 0.15 * 64  # measured 58.5
    assert u_pre < 3e-3  # measured 1.0e-3: the viscosity leaves the smooth infall alone
    assert 1.0 < r_shock / rs < 1.15  # measured 1.053
