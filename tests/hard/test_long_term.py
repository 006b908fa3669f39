"""Long-term stability: a static n = 1.5 polytrope (1000 particles) for 50
dynamical times sqrt(R^3 / G M) (about 3,300 steps).

Measured: |dE_tot/E| 1.2e-3, |dE_tot_int/E| 2.5e-5; the half-mass radius
within 4.5% of its start, the 90% radius up to 9% out (the surface of a
1000-particle star is a few h thick and relaxes outward; the 10^4-particle
test in tests/test_gravity.py holds the profile tighter)."""
import h5py
import numpy as np
import pytest

from parsph.analysis.errors import lagrangian_radii

pytestmark = pytest.mark.hard


def test_polytrope_fifty_dynamical_times(run, tmp_path):
    sim = run("polytrope", ["initial.n=1000", "initial.base=lattice", "initial.relax=0",
                             "run.t_end=50", "run.output_every=10"])
    assert sim.t == pytest.approx(50.0)
    d = np.genfromtxt(tmp_path / "diagnostics.csv", delimiter=",", names=True)
    assert np.max(np.abs(d["E_tot_int"] / d["E_tot_int"][0] - 1)) < 1e-4
    assert np.max(np.abs(d["E_tot"] / d["E_tot"][0] - 1)) < 5e-3
    radii = []
    for snap in sorted(tmp_path.glob("snap_*.h5")):
        with h5py.File(snap) as f:
            g = f["PartType0"]
            radii.append(lagrangian_radii(g["Coordinates"][...], g["Masses"][...]))
    drift = np.array(radii) / radii[0] - 1
    assert len(radii) == 6
    assert np.max(np.abs(drift[:, 1])) < 0.06  # half-mass radius
    assert np.max(np.abs(drift[:, 2])) < 0.15  # 90% radius
    assert np.all(np.isfinite(sim.store["u"])) and sim.store["u"].min() > 0
