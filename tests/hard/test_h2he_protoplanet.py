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
which fails). The run goes through ``mpirun -n 2`` (the same bits as one rank).
It takes 9 min of one core from an empty cache, more than make test's budget
allows a single test, so it runs when asked:
PARSPH_LONG_TESTS=1 .venv/bin/python -m pytest -s tests/hard/test_h2he_protoplanet.py"""
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from parsph.units import MJUP, MSUN

pytestmark = [pytest.mark.hard, pytest.mark.slow,
              pytest.mark.skipif(os.environ.get("PARSPH_LONG_TESTS") != "1",
                                 reason="9 minutes: PARSPH_LONG_TESTS=1 runs it")]
ROOT = Path(__file__).resolve().parents[2]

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


def launcher() -> list[str]:
    """mpirun on two ranks where there is one, else this interpreter alone."""
    exe = shutil.which("mpirun.openmpi") or shutil.which("mpirun")
    return [exe, "--oversubscribe", "-n", "2"] if exe else []


def test_h2_he_protoplanet_keeps_its_lagrangian_radii(tmp_path):
    sets = ["units.mass=msun", "units.length=au", "eos.kind=h2_he", f"initial.mass={MASS!r}",
            f"initial.radius={RADIUS!r}", f"initial.n={N}", "initial.base=glass",
            "initial.relax=5.0", f"run.t_end={10 * T_DYN!r}", f"run.output_every={T_DYN!r}"]
    env = dict(os.environ, PARSPH_CACHE=str(tmp_path / "cache"), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    cmd = launcher() + [sys.executable, "-m", "parsph", "run", "polytrope", "--quiet",
                        "--out", str(tmp_path / "run")]
    for item in sets:
        cmd += ["--set", item]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, env=env, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-3000:]
    radii = []
    for snap in sorted((tmp_path / "run").glob("snap_*.h5")):
        with h5py.File(snap) as f:
            g = f["PartType0"]
            for name in ("Coordinates", "Velocities", "InternalEnergy", "Density"):
                assert np.all(np.isfinite(g[name][...])), (snap.name, name)
            assert g["InternalEnergy"][...].min() > 0
            radii.append(lagrangian_radii(g["Coordinates"][...], g["Masses"][...]))
    radii = np.array(radii)
    assert len(radii) == 11
    drift = np.abs(radii / radii[0] - 1)
    for k, row in enumerate(drift):
        print(f"t = {k} t_dyn: |r / r_0 - 1| {np.round(row, 4)}")
    assert drift.max() < 0.05
