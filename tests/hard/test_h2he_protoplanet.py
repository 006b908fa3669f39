"""A protoplanet of h2_he gas holds its structure alone: 10 Jupiter masses within
0.1 au (msun/au units), the isentropic star of the H2/He EOS (T_c = 17,954 K,
216 times its mean density at the centre, Gamma_1 < 4/3 in the dissociation
layer and near hydrogen ionisation), a glass ball stretched to the model,
relaxed with the EOS for 5 dynamical times, then followed for 10 dynamical
times t_dyn = sqrt(R^3 / G M) = 0.324 (catalogue scene ``polytrope`` with the
EOS, the protoplanet of ``capture_h2he``).

Its Lagrangian radii (10, 25, 50, 75, 90% of the mass, about the centre of
mass) stay within 5% of their t = 0 values at every output (every t_dyn).
The model, glass and relaxed star are made in a cache of the test's own.
Measured (docs/capture_h2he.md): largest |r / r_0 - 1| 0.0396, 0.0273, 0.0209,
0.0135, 0.0084 at 4,000 particles (2,000 particles: 0.0549 at the 10% radius,
which fails); 9 min from an empty cache on one loaded core, so it runs only
when asked: PARSPH_LONG_TESTS=1 .venv/bin/python -m pytest tests/hard/test_h2he_protoplanet.py"""
import math
import os

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsph.prepare import simulation
from parsph.scene import load_scene
from parsph.units import MJUP, MSUN

pytestmark = [pytest.mark.hard, pytest.mark.slow,
              pytest.mark.skipif(os.environ.get("PARSPH_LONG_TESTS") != "1",
                                 reason="9 minutes: PARSPH_LONG_TESTS=1 runs it")]

N = 4000
MASS = 10 * MJUP / MSUN
RADIUS = 0.1
T_DYN = math.sqrt(RADIUS**3 / MASS)  # G = 1 in msun/au units
FRACTIONS = np.array([0.1, 0.25, 0.5, 0.75, 0.9])


def lagrangian_radii(pos: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """The radii about the centre of mass enclosing FRACTIONS of the mass."""
    centre = (mass[:, None] * pos).sum(axis=0) / mass.sum()
    r = np.linalg.norm(pos - centre, axis=1)
    order = np.argsort(r)
    enclosed = np.cumsum(mass[order]) / mass.sum()
    return np.interp(FRACTIONS, enclosed, r[order])


def test_h2_he_protoplanet_keeps_its_lagrangian_radii(tmp_path, monkeypatch):
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))
    sets = ["units.mass=msun", "units.length=au", "eos.kind=h2_he", f"initial.mass={MASS!r}",
            f"initial.radius={RADIUS!r}", f"initial.n={N}", "initial.base=glass",
            "initial.relax=5.0", f"run.t_end={10 * T_DYN!r}", f"run.output_every={T_DYN!r}"]
    sim = simulation(load_scene("polytrope", sets), comm=MPI.COMM_SELF, out_dir=tmp_path / "run",
                     quiet=True)
    sim.run()
    for f in ("pos", "vel", "u", "rho", "h"):
        assert np.all(np.isfinite(sim.store[f])), f
    assert sim.store["u"].min() > 0
    radii = []
    for snap in sorted((tmp_path / "run").glob("snap_*.h5")):
        with h5py.File(snap) as f:
            g = f["PartType0"]
            radii.append(lagrangian_radii(g["Coordinates"][...], g["Masses"][...]))
    radii = np.array(radii)
    assert len(radii) == 11
    drift = np.abs(radii / radii[0] - 1)
    for k, row in enumerate(drift):
        print(f"t = {k} t_dyn: |r / r_0 - 1| {np.round(row, 4)}")
    assert drift.max() < 0.05
