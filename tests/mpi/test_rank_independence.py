"""Results do not depend on the number of ranks: every run under mpirun -n P is
compared bitwise with the same run on one rank (computed on every rank).

Each rank holds only its own domain's particles, so the parallel fields are
gathered in rank order, which is the canonical (key, id) order."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.prepare import simulation
from parsph.scene import load_scene

CASES = {
    "sod": ("sod", ["run.max_steps=20"]),
    "sedov": ("sedov", ["initial.n=14", "run.max_steps=20"]),
    "sphere_heun_balsara": ("sphere", ["run.max_steps=10", "integrator.kind=heun",
                                       "viscosity.balsara=true"]),
    "box_iterative_gaussian": ("box", ["initial.n=10", "run.max_steps=10", "hydro.n_neigh=40",
                                       "hydro.h_method=iterative", "hydro.kernel=gaussian"]),
    "evrard": ("evrard", ["initial.n=2000", "run.max_steps=20"]),
    "plummer": ("plummer", ["initial.n=3000", "run.max_steps=20"]),
    "plummer_relative": ("plummer", ["initial.n=1000", "run.max_steps=20",
                                     "gravity.criterion=relative"]),
    "plummer_direct": ("plummer", ["initial.n=500", "run.max_steps=5", "gravity.method=direct"]),
    # hard cases (tests/hard) on several ranks
    "sedov_contrast": ("sedov", ["initial.n=12", "initial.u_ambient=1e-6", "run.max_steps=20"]),
    "cold_evrard": ("evrard", ["initial.n=1000", "initial.u0=0.001", "run.max_steps=30"]),
    "capture": ("capture", ["initial.n_1=400", "initial.n_2=100", "initial.relax=1",
                            "run.max_steps=20"]),
    # the tabulated H2/He gas in both bodies (models of the EOS, stretched glass balls)
    "capture_h2he": ("capture_h2he", ["initial.n_1=400", "initial.n_2=100", "initial.relax=0",
                                      "run.max_steps=10"]),
    "noh_conductivity": ("noh", ["initial.n=3000", "run.max_steps=20", "conductivity.alpha_u=1",
                                 "viscosity.reconstruct=false"]),
    # the catalogue scene: the velocity gradients reach the ghosts with the refresh
    "noh_reconstruct": ("noh", ["initial.n=3000", "run.max_steps=20"]),
    # block time steps (a step is a cycle): active subsets, ghost step lengths, and
    # wake-ups of particles on other ranks (sedov)
    "evrard_block": ("evrard", ["initial.n=2000", "run.max_steps=3",
                                "integrator.block_levels=4"]),
    "sedov_block": ("sedov", ["initial.n=14", "run.max_steps=2", "integrator.block_levels=5"]),
    # gravity only: the limiter's neighbours are the walk groups
    "plummer_block": ("plummer", ["initial.n=3000", "run.max_steps=3",
                                  "integrator.block_levels=4"]),
    "dust_sphere": ("plummer", ["initial.kind=random_sphere", "initial.n=1000", "initial.v_rms=0.0",
                                "initial.rotation=0.0", "run.max_steps=20"]),
    # grad-h SPH: h solved with the density (rounds of candidate radii across ranks),
    # pairs within the larger support, Omega and the softening terms on the ghosts
    "evrard_gradh": ("evrard", ["initial.n=2000", "run.max_steps=20", "hydro.formulation=gradh"]),
    "sod_gradh": ("sod", ["run.max_steps=20", "hydro.formulation=gradh"]),
    "box_gradh_gaussian": ("box", ["initial.n=10", "run.max_steps=10", "hydro.n_neigh=40",
                                   "hydro.kernel=gaussian", "hydro.formulation=gradh"]),
    "dust_gradh": ("plummer", ["initial.kind=random_sphere", "initial.n=1000", "initial.v_rms=0.0",
                               "initial.rotation=0.0", "run.max_steps=20",
                               "gravity.h_grav=gradh"]),
    "evrard_gradh_block": ("evrard", ["initial.n=2000", "run.max_steps=3",
                                      "integrator.block_levels=4", "hydro.formulation=gradh"]),
    "density_contrast": ("embedded_polytrope", ["initial.n=1000", "initial.n_medium=2000",
                                                "initial.relax=0", "run.max_steps=20"]),
}
FIELDS = ("id", "pos", "vel", "u", "h", "rho", "acc", "phi")


def simulate(name, sets, comm, tmp):
    sim = simulation(load_scene(name, sets + ["run.snapshots=false"]), comm=comm, out_dir=tmp,
                     quiet=True)
    sim.run()
    return sim


def gathered(sim, name):
    """A field of all ranks' particles in rank (= canonical) order, on every rank."""
    return np.concatenate(sim.domain.comm.allgather(sim.store[name]))


def assert_same_run(par, ref):
    assert par.dt_history == ref.dt_history
    for f in FIELDS:
        if f in ref.store:
            assert np.array_equal(gathered(par, f), ref.store[f]), f


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize("case", sorted(CASES))
def test_bitwise_across_rank_counts(case, tmp_path_factory):
    comm = MPI.COMM_WORLD
    name, sets = CASES[case]
    tmp = tmp_path_factory.mktemp(f"{case}_{comm.Get_rank()}")
    par = simulate(name, sets, comm, tmp / "par")
    ref = simulate(name, sets, MPI.COMM_SELF, tmp / "ref")
    assert_same_run(par, ref)
    # the ranks really split the work
    counts = comm.allgather(par.store.n)
    assert sum(counts) == ref.store.n and max(counts) < ref.store.n


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize("theta", [0.3, 0.5, 0.8])
def test_tree_forces_equal_serial(theta, tmp_path_factory):
    """Forces of the distributed Barnes-Hut walk equal the serial tree's, bitwise."""
    comm = MPI.COMM_WORLD
    tmp = tmp_path_factory.mktemp(f"theta_{comm.Get_rank()}")
    sets = ["initial.n=4000", "run.max_steps=1", f"gravity.theta={theta}"]
    par = simulate("plummer", sets, comm, tmp / "par")
    ref = simulate("plummer", sets, MPI.COMM_SELF, tmp / "ref")
    for f in ("agrav", "phi", "pos"):
        assert np.array_equal(gathered(par, f), ref.store[f]), f
    imported = comm.allreduce(par.domain.exchange_counts.get("imported nodes", 0))
    assert imported > 0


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
    assert_same_run(par, ref)
    assert min(comm.allgather(par.store.n)) == 0
