"""Results do not depend on the number of ranks: every run under mpirun -n P is
compared bitwise with the same run on one rank (computed on every rank)."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.scene import load_scene

CASES = {
    "sod": ("sod", ["run.max_steps=20"]),
    "sedov": ("sedov", ["initial.n=12", "run.max_steps=20"]),
    "sphere_heun_balsara": ("sphere", ["run.max_steps=10", "integrator.kind=heun",
                                       "viscosity.balsara=true"]),
    "box_iterative_gaussian": ("box", ["initial.n=10", "run.max_steps=10", "hydro.n_neigh=40",
                                       "hydro.h_method=iterative", "hydro.kernel=gaussian"]),
    "evrard": ("evrard", ["initial.n=1000", "run.max_steps=20"]),
    "plummer_relative": ("plummer", ["initial.n=1000", "run.max_steps=20",
                                     "gravity.criterion=relative"]),
}
FIELDS = ("pos", "vel", "u", "h", "rho", "acc", "phi")


def simulate(name, sets, comm, tmp):
    sim = Simulation(load_scene(name, sets + ["run.snapshots=false"]), comm=comm, out_dir=tmp,
                     quiet=True)
    sim.run()
    return sim


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize("case", sorted(CASES))
def test_bitwise_across_rank_counts(case, tmp_path_factory):
    comm = MPI.COMM_WORLD
    name, sets = CASES[case]
    tmp = tmp_path_factory.mktemp(f"{case}_{comm.Get_rank()}")
    par = simulate(name, sets, comm, tmp / "par")
    ref = simulate(name, sets, MPI.COMM_SELF, tmp / "ref")
    assert par.dt_history == ref.dt_history
    assert np.array_equal(par.store["id"], ref.store["id"])
    for f in FIELDS:
        if f in ref.store:
            assert np.array_equal(par.store[f], ref.store[f]), f
    # every rank holds the same bits
    for f in ("pos", "vel"):
        gathered = comm.allgather(par.store[f].tobytes())
        assert all(g == gathered[0] for g in gathered), f


@pytest.mark.mpi(min_size=2)
def test_more_ranks_than_particles(tmp_path_factory):
    """A rank that owns no particle takes part in every collective without hanging."""
    comm = MPI.COMM_WORLD
    tmp = tmp_path_factory.mktemp(f"tiny_{comm.Get_rank()}")
    n = comm.Get_size() - 1
    sets = [f"initial.n={n}", "run.max_steps=3", "hydro.n_neigh=2"]
    par = simulate("sphere", sets, comm, tmp / "par")
    ref = simulate("sphere", sets, MPI.COMM_SELF, tmp / "ref")
    assert par.step_count == ref.step_count >= 1
    assert np.array_equal(par.store["pos"], ref.store["pos"])
