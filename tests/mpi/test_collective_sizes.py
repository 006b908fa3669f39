"""No collective carries data that grows with N or with the number of groups.

Every call a step makes through the Domain is recorded (``Domain.log``): the
collectives (reductions, allgathers, the Alltoall of counts) and the
point-to-point row exchanges. The collectives must stay below C x P bytes
received per rank whatever N is, with

    C = 34,000 bytes: the largest, the top-leaf records of the distributed tree
        (25 doubles = 200 bytes each), has at most 8 top leaves per level (21
        Morton levels) per rank boundary: 8 x 21 x 200 = 33,600 bytes per rank.
        The others are smaller per rank: the decomposition's cell statistics
        (32 bytes per cell, at most 9 x 21 cells per boundary: 6,048), the halo
        summaries (8 boxes x 8 doubles: 512), the Alltoall of counts (16).

and, measured rather than bounded, they do not grow from N to 8 N while the
point-to-point bytes do (a domain's surface)."""
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.scene import load_scene

C_BYTES_PER_RANK = 34_000

SCENES = {
    "evrard": [],
    "evrard_block": ["integrator.block_levels=4"],
}


def logged_steps(name: str, n: int, tmp, steps: int = 2) -> list[tuple[str, int, int]]:
    """The Domain calls of ``steps`` steps after the first (every rank's own)."""
    sets = SCENES[name] + [f"initial.n={n}", "run.snapshots=false"]
    sim = Simulation(load_scene("evrard", sets), comm=MPI.COMM_WORLD, out_dir=tmp, quiet=True)
    sim.initialise()
    sim.step()
    sim.domain.log = []
    for _ in range(steps):
        sim.step()
    log, sim.domain.log = sim.domain.log, None
    return log


def largest(log, p2p: bool) -> int:
    return max((i for k, _, i in log if (k == "p2p") == p2p), default=0)


@pytest.mark.mpi(min_size=4)
@pytest.mark.parametrize("name", sorted(SCENES))
def test_collectives_bounded_by_ranks(name, tmp_path_factory):
    comm = MPI.COMM_WORLD
    P = comm.Get_size()
    tmp = comm.bcast(str(tmp_path_factory.mktemp("cs")) if comm.rank == 0 else None)
    small = logged_steps(name, 2000, tmp + "/small")
    big = logged_steps(name, 16000, tmp + "/big")
    kinds = {k for k, _, _ in small + big}
    assert kinds <= {"allreduce", "allgather", "allgatherv", "alltoall", "exscan", "p2p"}, kinds
    assert "p2p" in kinds and "alltoallv" not in kinds
    for k, out, got in small + big:
        if k != "p2p":
            assert got <= C_BYTES_PER_RANK * P, (k, got)
    # whole-job figures: the largest collective any rank saw, the p2p totals
    coll = comm.allreduce(max(largest(small, False), 1), op=MPI.MAX), \
        comm.allreduce(largest(big, False), op=MPI.MAX)
    p2p = comm.allreduce(sum(i for k, _, i in small if k == "p2p"), op=MPI.SUM), \
        comm.allreduce(sum(i for k, _, i in big if k == "p2p"), op=MPI.SUM)
    assert coll[1] <= 1.25 * coll[0], coll  # the collectives do not grow with N ...
    assert p2p[1] >= 2.0 * p2p[0], p2p  # ... the ghost and subtree rows do
