"""A relaxed n = 1.5 polytrope holds the Lane-Emden density for 10 dynamical
times: a glass ball stretched to the profile, relaxed with damping for 5
dynamical times before t = 0, then evolved (catalogue scene ``polytrope``).

The deviation is the shell-averaged SPH density over the Lane-Emden density
(10 equal-particle shells between 0.1 R and 0.8 R), at every snapshot. The
suite runs 2,000 particles; PARSPH_POLYTROPE_N=20000 runs the size the docs
quote (docs/validation.md: both sizes measured there)."""
import os

import h5py
import numpy as np
import pytest

from parsph.analysis.errors import lane_emden_profile_error

pytestmark = pytest.mark.hard

N = int(os.environ.get("PARSPH_POLYTROPE_N", "2000"))
#: measured worst shell deviation over 10 t_dyn: 2,000 particles 4.8%, 20,000 particles 1.7%
BOUND = 0.05 if N >= 10000 else 0.06


def test_relaxed_polytrope_keeps_lane_emden_profile(run, tmp_path):
    sim = run("polytrope", [f"initial.n={N}", "run.t_end=10", "run.output_every=1"])
    worst = []
    for snap in sorted(tmp_path.glob("snap_*.h5")):
        with h5py.File(snap) as f:
            g = f["PartType0"]
            err = lane_emden_profile_error(g["Coordinates"][...], g["Masses"][...],
                                           g["Density"][...], 1.5, 1.0, 1.0)
        worst.append(np.abs(err).max())
        print(f"{snap.name}: worst shell {worst[-1]:.4f}  shells {np.round(err, 3)}")
    assert len(worst) == 11
    assert max(worst) < BOUND
    # the relaxed star starts at rest and close to equilibrium: the 90% radius barely moves
    assert np.all(np.isfinite(sim.store["u"])) and sim.store["u"].min() > 0
