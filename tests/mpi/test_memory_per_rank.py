"""Memory per rank: the particles a rank works on, never the whole set.

numpy's allocations are traced (tracemalloc) while a scene's initial conditions
are made and while one step runs, on P ranks and, on each rank alone, on one;
every figure is a second run's, after the first has filled the process's
one-time caches. With a constant C = 1 MB (bookkeeping that does not scale
with the rank's particles):

* making the ICs takes at most 1.3 x (serial / P) + C on each rank;
* a step takes at most 1.3 x (serial bytes per particle) x (own + ghosts) + C:
  at this small N the ghosts are 30-70% of the own particles (a domain's
  surface); at N = 10^6 they are a few per cent and the bound becomes the
  1.3 x (serial / P) of docs/performance.md;
* the store holds 1/P of the serial store's bytes (to the load balance, 10%).

Each bound fails for the whole set on one rank."""
import tracemalloc

import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.scene import load_scene

SETS = ["initial.n=12000", "run.snapshots=false"]
FACTOR, CONSTANT = 1.3, 1_000_000


def traced(comm, tmp: str) -> dict:
    """Peaks of traced memory (bytes) making the ICs and in a step after the
    first, and the store's array bytes."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    sim = Simulation(load_scene("evrard", SETS), comm=comm, out_dir=tmp, quiet=True)
    ics = tracemalloc.get_traced_memory()[1]
    sim.initialise()
    sim.step()
    tracemalloc.reset_peak()
    sim.step()
    step = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    store = sum(v.nbytes for v in sim.store.rows(slice(None)).values())
    return {"ics": ics, "step": step, "store": store, "own": sim.store.n,
            "ghosts": sim.workstore.halo.n_ghosts,
            "imported": sim.domain.exchange_counts.get("imported particles", 0)}


@pytest.mark.mpi(min_size=2)
def test_memory_per_rank_is_a_share(tmp_path_factory):
    comm = MPI.COMM_WORLD
    P = comm.Get_size()
    tmp = str(tmp_path_factory.mktemp(f"mem{comm.rank}"))
    for _ in range(2):  # the second run of each counts
        serial = traced(MPI.COMM_SELF, tmp + "/one")
    for _ in range(2):
        mine = traced(comm, comm.bcast(tmp + "/par" if comm.rank == 0 else None))
    ics_bound = FACTOR * serial["ics"] / P + CONSTANT
    per_particle = serial["step"] / serial["own"]
    step_bound = FACTOR * per_particle * (mine["own"] + mine["ghosts"]) + CONSTANT
    assert mine["ics"] <= ics_bound, (mine, serial)
    assert mine["step"] <= step_bound, (mine, serial)
    assert mine["store"] <= 1.1 * serial["store"] / P, (mine, serial)
    # the bounds are not loose: the whole set on one rank breaks them
    assert serial["ics"] > ics_bound and serial["step"] > step_bound
