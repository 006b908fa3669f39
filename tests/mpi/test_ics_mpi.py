"""The engine's initial particles under mpirun: every rank of -n P generates its
own rows through the Simulation (no whole set anywhere), and the ranks' rows,
concatenated in rank order, are bit for bit the one-rank Simulation's, for
every generator kind (the cases of tests/test_ics_per_rank.py)."""
import sys
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' helper modules

from test_ics_per_rank import CASES, fake_inputs, file_scene, make_scene  # noqa: E402

from parsph.engine import Simulation  # noqa: E402

FIELDS = ("id", "pos", "vel", "mass", "u")


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize("kind,case", [(k, i) for k in CASES for i in range(len(CASES[k]))])
def test_engine_shares_are_the_serial_set(kind, case, tmp_path_factory, monkeypatch):
    comm = MPI.COMM_WORLD
    tmp = Path(comm.bcast(str(tmp_path_factory.mktemp("ics")) if comm.rank == 0 else None))
    monkeypatch.setenv("PARSPH_CACHE", str(tmp / "cache"))
    name, sets = CASES[kind][case]
    if comm.rank == 0:  # the stand-in stored inputs and the IC file, written once
        fake_inputs(make_scene(name, sets, tmp))
    comm.Barrier()
    # (the IC file too was written by rank 0 alone)
    scene = file_scene(tmp / "ics.h5") if kind == "file" else make_scene(name, sets, tmp)
    par = Simulation(scene, comm=comm, out_dir=tmp / "par", quiet=True).store
    one = Simulation(scene, comm=MPI.COMM_SELF, out_dir=tmp / f"one{comm.rank}", quiet=True).store
    lo = comm.exscan(par.n) or 0
    assert comm.allreduce(par.n) == one.n
    assert par.n == (comm.rank + 1) * one.n // comm.size - comm.rank * one.n // comm.size
    for f in FIELDS:
        if f in one:
            assert np.array_equal(par[f], one[f][lo:lo + par.n]), f
