"""A pair term from outside the package (tests/pair_drag.py) gives the same bits on
several ranks as on one: what it reads of its neighbours reaches the ghosts."""
import sys
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' helper modules

from pair_drag import PairDrag  # noqa: E402

from parsph.effects import register_effect, unregister_effect  # noqa: E402
from parsph.engine import Simulation  # noqa: E402
from parsph.scene import load_scene  # noqa: E402

FIELDS = ("id", "pos", "vel", "u", "h", "rho", "acc", "du")


@pytest.fixture
def drag():
    register_effect(PairDrag)
    yield
    unregister_effect("pair_drag")


def simulate(sets, comm, tmp):
    sim = Simulation(load_scene("noh", sets + ["run.snapshots=false"]), comm=comm, out_dir=tmp,
                     quiet=True)
    sim.run()
    return sim


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize("others", [["viscosity=off", "conductivity=off"], []],
                         ids=["drag-only", "with-viscosity-and-conductivity"])
def test_drag_bitwise_across_rank_counts(drag, others, tmp_path_factory):
    comm = MPI.COMM_WORLD
    sets = ["initial.n=1500", "run.max_steps=10", "pair_drag.k=0.7"] + others
    tmp = tmp_path_factory.mktemp(f"drag_{comm.Get_rank()}")
    par = simulate(sets, comm, tmp / "par")
    ref = simulate(sets, MPI.COMM_SELF, tmp / "ref")
    assert "drag.pair" in par.pipeline()["effects"]
    assert par.dt_history == ref.dt_history
    for f in FIELDS:
        if f in ref.store:
            assert np.array_equal(np.concatenate(comm.allgather(par.store[f])), ref.store[f]), f
    counts = comm.allgather(par.store.n)
    assert sum(counts) == ref.store.n and max(counts) < ref.store.n
