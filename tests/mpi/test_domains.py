"""Domain decomposition under MPI: ghost completeness, load balance, migration.

Every test builds its particle set once on every rank (the same bits), hands
it to a parallel simulation (each rank keeps its share, the first sort moves
particles to their domains) and, where it compares, to a one-rank simulation."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.particles import ParticleStore
from parsph.scene import load_scene

COMM = MPI.COMM_WORLD


def initial_store(scene, tmp, modify=None) -> ParticleStore:
    """The scene's initial particles (optionally changed by ``modify``)."""
    store = Simulation(scene, comm=MPI.COMM_SELF, out_dir=tmp / "ics", quiet=True).store
    if modify is not None:
        modify(store)
    return store


def copy(store):
    return ParticleStore.from_arrays({k: v.copy() for k, v in store.rows(slice(None)).items()})


def gathered(sim, name):
    return np.concatenate(COMM.allgather(sim.store[name]))


def clustered(store, seed=3):
    """Plummer positions (strongly centrally condensed) in place of the scene's."""
    rng = np.random.default_rng(seed)
    m = rng.uniform(0.0, 0.99, store.n)
    r = 0.1 / np.sqrt(m ** (-2.0 / 3.0) - 1.0)
    v = rng.normal(size=(store.n, 3))
    store["pos"] = r[:, None] * v / np.linalg.norm(v, axis=1)[:, None]
    store["vel"] = 0.0


def neighbour_ids(sim):
    """Per own particle (by id): the ids of its neighbour list, in list order."""
    sim.ctx.enter_halo(None)
    ctx = sim.ctx
    d = next(e for e in sim.effects if e.name == "hydro.density")
    d.neighbours(ctx)
    ids = ctx.store["id"]
    out = {int(ids[i]): ids[ctx.nbr_idx[ctx.nbr_off[t]:ctx.nbr_off[t + 1]]]
           for t, i in enumerate(range(ctx.lo, ctx.hi))}
    sim.workstore.leave(sim.store, sim.ctx)
    return out, sim.workstore.halo.n_ghosts


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize("layout", ["random", "plummer"])
def test_ghosts_complete(layout, tmp_path_factory):
    """Every pair with r < 2 h_ij (M4) across a domain boundary is in the lists,
    in canonical order, compared with a brute-force list over all particles."""
    tmp = tmp_path_factory.mktemp(f"ghosts_{COMM.Get_rank()}")
    scene = load_scene("sphere", ["initial.n=3000", "run.snapshots=false"])
    store = initial_store(scene, tmp, clustered if layout == "plummer" else None)
    sim = Simulation(scene, comm=COMM, out_dir=tmp / "par", quiet=True, store=copy(store))
    sim.initialise()
    lists, n_ghosts = neighbour_ids(sim)
    pos, h, ids = gathered(sim, "pos"), gathered(sim, "h"), gathered(sim, "id")
    rank_of = np.repeat(np.arange(COMM.Get_size()), COMM.allgather(sim.store.n))
    cross = 0
    for i in np.flatnonzero(np.isin(ids, list(lists))):
        d = pos[i] - pos  # the pair loops' arithmetic, so the edge cases agree
        d2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]
        reach = h[i] + h  # support 2 h_ij = h_i + h_j
        expect = np.flatnonzero(d2 < reach * reach)
        cross += int(np.count_nonzero(rank_of[expect] != rank_of[i]))
        assert np.array_equal(lists[int(ids[i])], ids[expect]), int(ids[i])
    assert COMM.allreduce(cross) > 100  # the test exercises domain boundaries
    assert COMM.allreduce(n_ghosts) > 0


@pytest.mark.mpi(min_size=2)
def test_load_balance_clustered(tmp_path_factory):
    """A Plummer set whose first split is drawn from misleading cost weights (the
    half x < 0 weighted 20x) starts out imbalanced; after rebalancing on the
    measured interactions the max/mean cost per rank is below 1.1."""
    tmp = tmp_path_factory.mktemp(f"balance_{COMM.Get_rank()}")
    scene = load_scene("plummer", ["initial.n=6000", "run.max_steps=4", "run.snapshots=false"])

    def misleading(store):
        store["cost"] = np.where(store["pos"][:, 0] < 0.0, 20, 1)

    sim = Simulation(scene, comm=COMM, out_dir=tmp, quiet=True,
                     store=initial_store(scene, tmp, misleading))
    sim.initialise()
    first = np.array(COMM.allgather(int(sim.store["cost"].sum())), float)
    sim.run()
    costs = np.array(COMM.allgather(int(sim.store["cost"].sum())), float)
    before, after = first.max() / first.mean(), costs.max() / costs.mean()
    if COMM.Get_rank() == 0:
        print(f"cost imbalance at -n {COMM.Get_size()}: first split {before:.3f}, after "
              f"rebalancing {after:.3f} ({sim.order.decomp.rebalances} rebalances)")
    assert before > 1.2
    assert after < 1.1
    assert sim.order.decomp.rebalances >= 2


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize("scene_name", ["box", "plummer"])
def test_fast_stream_migrates(scene_name, tmp_path_factory):
    """A stream fast enough to cross many domains in one step (periodic box:
    wrapping round it, no viscosity to slow it; open Plummer sphere: flying far
    out) ends on the right ranks with the serial run's bits, and no particle
    is lost or doubled."""
    tmp = tmp_path_factory.mktemp(f"stream_{scene_name}_{COMM.Get_rank()}")
    sets = ["run.max_steps=6", "run.snapshots=false"]
    sets += ["initial.n=12", "viscosity=off"] if scene_name == "box" else ["initial.n=1500"]
    scene = load_scene(scene_name, sets)

    def stream(store):
        slab = np.abs(store["pos"][:, 1] - store["pos"][:, 1].mean()) < 0.1
        store["vel"][slab, 0] += 2e3  # ~10 box lengths a step
        store["vel"][slab, 2] -= 7e2

    store = initial_store(scene, tmp, stream)
    par = Simulation(scene, comm=COMM, out_dir=tmp / "par", quiet=True, store=copy(store))
    par.run()
    ref = Simulation(scene, comm=MPI.COMM_SELF, out_dir=tmp / "ref", quiet=True, store=copy(store))
    ref.run()
    assert par.dt_history == ref.dt_history
    for f in ("id", "pos", "vel", "u", "h"):
        if f in ref.store:
            assert np.array_equal(gathered(par, f), ref.store[f]), f
    assert np.array_equal(np.sort(gathered(par, "id")), np.arange(store.n))
    assert par.order.decomp.migrated_total > 0.1 * store.n
    # each rank owns the keys between its splitters
    keys = par.order.keys
    splitters = par.order.decomp.splitters.astype(np.int64)
    sp = np.concatenate(([0], splitters, [np.iinfo(np.int64).max]))
    r = COMM.Get_rank()
    assert keys.size == 0 or (keys.astype(np.int64).min() >= sp[r]
                              and keys.astype(np.int64).max() < sp[r + 1])


@pytest.mark.mpi(min_size=2)
def test_run_rate_counts_every_ranks_updates(tmp_path_factory):
    """The log's "particle updates/s" is the run's: every rank's updates over the
    step time (it was rank 0's share alone, half the figure on two ranks)."""
    tmp = tmp_path_factory.mktemp("rate") if COMM.rank == 0 else None
    tmp = COMM.bcast(tmp)
    scene = load_scene("box", ["initial.n=8", "run.max_steps=3", "hydro.n_neigh=20",
                               "run.snapshots=false"])
    sim = Simulation(scene, comm=COMM, out_dir=tmp / "run", quiet=True)
    result = sim.run()
    total = COMM.allreduce(sim.work["updates"])
    assert total == 3 * 512 and sim.work["updates"] < total
    assert result.updates_per_second * sim.output.step_seconds == pytest.approx(total, rel=1e-12)
