"""Noh implosion in 3D (catalogue scene ``noh``, 20,000 particles, t = 0.6):
stable and converging, but NOT yet within the 10% of the exact post-shock
density 64 that the thesis's codes with artificial conductivity reach.

What standard SPH (alpha = 1, beta = 2, no conductivity) gives here is
asserted so that a regression shows: the wall-heating entropy at the centre
keeps the density low far out (docs/validation.md has the profiles at 20,000
and 100,000 particles). Checked: finite, u > 0; no particle passes through
the centre (every particle inside 0.2 r_s has slowed to |v_r| < 0.1 v_0);
the shocked gas is at rest; the outer post-shock density (0.7-1.0 r_s) is
at least half of 64; the smeared shock ends within 1.4 r_s.

Measured at 20,000 particles: outer post-shock density 36.4 (0.57 of 64),
centre 10.2, |v_r| < 0.003 v_0 at the centre, mean |v_r| 0.034 v_0 behind the
shock, shock edge at 1.31 r_s; at 100,000 particles (-n 2, 206 s) the outer
density is 46-53 and the edge at 1.12 r_s."""
import numpy as np
import pytest

from parsph.analysis.noh import shock_radius

pytestmark = pytest.mark.hard


def test_noh_implosion_is_stable(run):
    sim = run("noh", ["run.output_every=0", "run.snapshots=false"])
    s = sim.store
    assert np.all(np.isfinite(s["u"])) and s["u"].min() > 0
    r = np.linalg.norm(s["pos"], axis=1)
    vr = np.sum(s["pos"] * s["vel"], axis=1) / np.maximum(r, 1e-12)
    rs = shock_radius(sim.t)
    centre = r < 0.2 * rs
    outer = (r > 0.7 * rs) & (r < rs)
    # the shock: where the infall drops below half of v0, outside the post-shock gas
    shocked = (r > 0.5 * rs) & (vr > -0.5)
    r_shock = np.percentile(r[shocked], 99)
    rho_outer = s["rho"][outer].mean()
    print(f"Noh 20k t={sim.t}: outer post-shock rho {rho_outer:.1f} (exact 64), centre "
          f"{s['rho'][centre].mean():.1f}, |v_r| centre max {np.abs(vr[centre]).max():.3f}, "
          f"shock at {r_shock / rs:.3f} r_s")
    assert centre.sum() > 0 and np.abs(vr[centre]).max() < 0.1
    assert np.abs(vr[outer]).mean() < 0.05
    assert rho_outer > 0.5 * 64  # measured 0.57 of 64: far from the 10% target
    assert 1.0 < r_shock / rs < 1.4
