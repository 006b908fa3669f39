"""Block (power-of-two) time steps: the timeline arithmetic, evaluations of an
active subset, the neighbour-criterion limit and the Saitoh-Makino wake-ups, the
measured drift rates of rho and h, accuracy against global steps and second-order
convergence. Rank independence is in tests/mpi, restarts in test_io, threads in
test_threads, energy through shocks and the Evrard bounce in tests/hard."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.errors import SceneError
from parsph.integrate.block import (TICKS, BlockLeapfrog, floor_pow2, in_ticks, level_lengths,
                                    lowest_bit, neighbour_limited)
from parsph.integrate.block_arrays import kick_rows, predict_all
from parsph.io.diagnostics import conserved
from parsph.scene import load_scene
from parsph.tree.groups import scatter_minimum


def test_level_lengths_are_the_longest_powers_of_two_that_fit():
    cycle = 3.0
    dt = np.array([5.0, 3.0, 2.9999, 1.5, 1.4, 0.75, 3.0 / 2 ** 39, 1e-300, np.inf])
    L = level_lengths(dt, cycle)
    steps = L * (cycle / TICKS)
    assert np.all(steps[:-2] <= dt[:-2])
    assert np.all(L[:7] == TICKS >> np.array([0, 0, 1, 1, 2, 2, 39]))
    assert L[7] == TICKS >> 40 and L[8] == TICKS  # clipped at the deepest level / the cycle
    assert np.all((L & (L - 1)) == 0)


def test_floor_pow2_and_lowest_bit():
    n = np.array([1, 2, 3, 4, 7, 8, 9, 4 * (TICKS >> 3) - 1])
    assert floor_pow2(n).tolist() == [1, 2, 2, 4, 4, 8, 8, TICKS >> 2]
    assert lowest_bit(0) == TICKS and lowest_bit(12) == 4 and lowest_bit(TICKS >> 1) == TICKS >> 1


def test_a_much_faster_neighbour_sets_the_level():
    """A neighbour's criterion counts where it is below 1/contrast of the particle's own."""
    dt = np.array([1.0, 1.0, 1.0, np.inf, 0.3])
    nearest = np.array([1.0, 0.6, 0.4, 0.1, 0.2])
    assert neighbour_limited(dt, nearest, 2.0).tolist() == [1.0, 1.0, 0.4, 0.1, 0.3]
    assert neighbour_limited(dt, nearest, 3.0).tolist() == [1.0, 1.0, 1.0, 0.1, 0.3]
    assert neighbour_limited(dt, nearest, 0.0).tolist() == dt.tolist()
    tick = 3.0 / TICKS  # criteria in whole ticks, never past the cycle
    got = in_ticks(np.array([3.0, 1.5, 7.0, np.inf, 0.0]), tick)
    assert got.tolist() == [TICKS, TICKS // 2, TICKS, TICKS, 0]


def test_substep_loops_match_numpy_bit_for_bit():
    """The kick, prediction and reverse-minimum loops give numpy's bits."""
    rng = np.random.default_rng(3)
    n = 500
    vel, acc = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    u, du = rng.random(n), rng.normal(size=n)
    rows = np.sort(rng.choice(n, 120, replace=False))
    half = rng.random(rows.size) * 1e-3
    v, w = vel.copy(), u.copy()
    kick_rows(v, acc, rows, half)
    kick_rows(w, du, rows, half)
    vel[rows] += half[:, None] * acc[rows]
    u[rows] += half * du[rows]
    assert np.array_equal(v, vel) and np.array_equal(w, u)
    tick = 0.7 / TICKS
    tb = rng.integers(0, TICKS >> 2, n)
    te = tb + (TICKS >> rng.integers(3, 30, n))
    now = int(te.max())
    ahead = (now - 0.5 * (tb + te)) * tick
    out, uout = np.empty_like(vel), np.empty_like(u)
    predict_all(vel, acc, tb, te, now, tick, out)
    predict_all(u, du, tb, te, now, tick, uout)
    assert np.array_equal(out, vel + ahead[:, None] * acc)
    assert np.array_equal(uout, u + ahead * du)
    off = np.concatenate([[0], np.cumsum(rng.integers(0, 9, 60))])
    idx = rng.integers(0, 80, off[-1])
    values = rng.integers(0, 1000, 60)
    got = np.full(80, TICKS, np.int64)
    scatter_minimum(off, idx, values, got)
    want = np.full(80, TICKS, np.int64)
    np.minimum.at(want, idx, np.repeat(values, np.diff(off)))
    assert np.array_equal(got, want) and (got < TICKS).any()


def test_block_steps_need_leapfrog():
    with pytest.raises(SceneError, match="block_levels = 3 needs kind = 'leapfrog'"):
        load_scene("sphere", ["integrator.kind=heun", "integrator.block_levels=3"])


@pytest.mark.parametrize("value", ["0.5", "-1", "nan", "inf"])
def test_block_contrast_must_shorten_steps(value):
    with pytest.raises(SceneError, match="block_contrast"):
        load_scene("sedov", ["integrator.block_levels=3", f"integrator.block_contrast={value}"])


def _initialised(name, sets, tmp_path):
    sim = Simulation(load_scene(name, sets + ["run.snapshots=false", "run.output_every=0"]),
                     comm=MPI.COMM_SELF, out_dir=tmp_path, quiet=True)
    sim.initialise()
    return sim


FIELDS = ("h", "rho", "acc", "du", "mumax", "divv")


@pytest.mark.parametrize("name,sets", [
    ("sedov", ["initial.n=12"]),
    ("sod3d", ["viscosity.balsara=true"]),
])
def test_subset_evaluation_equals_full_on_its_rows(name, sets, tmp_path):
    """Evaluated for a random subset, hydro gives the active rows the bits of the
    full evaluation at the same state and leaves every other row alone."""
    sim = _initialised(name, sets + ["integrator.block_levels=3"], tmp_path)
    s = sim.store
    args = (s["vel"], s["u"])
    sim.evaluate(*args)  # the first evaluation finds h without a guess: other round-off
    before = {f: s[f].copy() for f in FIELDS if f in s}
    sim.evaluate(*args)
    full = {f: s[f].copy() for f in before}
    active = np.flatnonzero(np.random.default_rng(1).random(s.n) < 0.3)
    for f, v in before.items():
        s[f] = v
    sim.evaluate(*args, active=active)
    rest = np.setdiff1d(np.arange(s.n), active)
    for f in before:
        assert np.array_equal(s[f][active], full[f][active]), f
        assert np.array_equal(s[f][rest], before[f][rest]), f
    every = np.arange(s.n)  # an explicit full subset is the full evaluation
    sim.evaluate(*args, active=every)
    for f in before:
        assert np.array_equal(s[f], full[f]), f


def test_subset_gravity_within_the_force_error(tmp_path):
    """Gravity walks for active particles alone open the tree from their own box:
    different lists, the same forces to well within the tree's error."""
    sim = _initialised("evrard", ["initial.n=2000", "integrator.block_levels=3"], tmp_path)
    s = sim.store
    args = (s["vel"], s["u"])
    sim.evaluate(*args)
    full = s["agrav"].copy()
    active = np.flatnonzero(np.random.default_rng(2).random(s.n) < 0.2)
    sim.evaluate(*args, active=active)
    diff = np.linalg.norm(s["agrav"][active] - full[active], axis=1)
    rel = np.sqrt(np.mean(diff ** 2) / np.mean(np.sum(full[active] ** 2, axis=1)))
    assert 0 < rel < 2e-3, rel


def _run_to(name, sets, tmp_path):
    sim = _initialised(name, sets, tmp_path)
    e0 = conserved(sim.view)
    sim.advance()
    w = sim.work
    return sim, e0, conserved(sim.view), w["updates"], w["evaluations"], w["woken"]


def test_sedov_blast_with_block_steps(tmp_path):
    """A blast in cold gas spans five levels: the limiter wakes the particles the shock
    reaches; the shock radius stays that of global steps and the energy error within
    twice theirs, at a fraction of the particle updates; a sharper neighbour limit
    (block_contrast 2) costs updates and conserves energy better. Measured |dE/E|:
    2.1e-4 global, 3.6e-4 block (0.33 of the updates), 1.3e-4 at contrast 2 (0.36)."""
    from parsph.analysis.errors import sedov_radius_error

    sets = ["initial.n=16", "run.t_end=0.03"]
    glob = _run_to("sedov", sets, tmp_path / "global")
    block = _run_to("sedov", sets + ["integrator.block_levels=5"], tmp_path / "block")
    for sim, e0, e1, *_ in (glob, block):
        s = sim.store
        err = sedov_radius_error(s["pos"], s["vel"], s["mass"], sim.t, 1.0, 1.0, 5 / 3)
        assert abs(err) < 0.04, err
    updates, woken = block[3], block[5]
    assert woken > 100
    assert updates < 0.4 * glob[3], (updates, glob[3])

    def energy_error(run):
        return abs(run[2]["E_tot"] - run[1]["E_tot"]) / abs(run[1]["E_tot"])

    assert energy_error(block) < 2.0 * energy_error(glob), (energy_error(block),
                                                             energy_error(glob))
    sharp = _run_to("sedov", sets + ["integrator.block_levels=5", "integrator.block_contrast=2"],
                    tmp_path / "sharp")
    assert sharp[3] > updates and energy_error(sharp) < energy_error(block)
    assert sharp[3] < 0.5 * glob[3]


def test_second_order_in_the_step_factors(tmp_path):
    """Evrard (gravity + hydro, three levels): halving the Courant and force factors
    cuts the energy error (time-integrated potential) at least threefold."""
    errs = []
    for c in (0.3, 0.15):
        sets = ["initial.n=1000", "run.t_end=0.6", "integrator.block_levels=3",
                f"integrator.courant={c}", f"integrator.force_factor={c}"]
        _, e0, e1, *_ = _run_to("evrard", sets, tmp_path / str(c))
        errs.append(abs(e1["E_tot_int"] - e0["E_tot_int"]) / abs(e0["E_tot_int"]))
    assert errs[1] < errs[0] / 3, errs


def test_gravity_only_limiter_uses_walk_groups(tmp_path, monkeypatch):
    """Without neighbour lists the limiter's neighbours are the gravity walk groups:
    after every wake-up, no particle's step outlasts ratio times the new step of an
    active member of its group, unless it ends by then."""
    from parsph.integrate.block import BlockLeapfrog
    from parsph.physics.gravity import GROUP_SIZE
    from parsph.tree.search import walk_groups

    checked = []
    wake = BlockLeapfrog._wake
    runs = []  # the simulation whose context the check reads

    def checked_wake(self, stepping, want, now, tick):
        wake(self, stepping, want, now, tick)
        ctx = runs[0].ctx
        s, f = stepping.store, ctx.forest
        new = np.full(s.n, TICKS, np.int64)
        new[ctx.targets] = want
        for a, b in walk_groups(f.leaf, f.start, f.end, f.next, 0, s.n, GROUP_SIZE):
            m = new[a:b].min()
            length = s["tick_end"][a:b] - s["tick_begin"][a:b]
            assert np.all((length <= self.ratio * m) | (s["tick_end"][a:b] <= now + m))
        checked.append(int((new < TICKS).sum()))

    monkeypatch.setattr(BlockLeapfrog, "_wake", checked_wake)
    sim = _initialised("plummer", ["initial.n=2000", "integrator.block_levels=4"], tmp_path)
    runs.append(sim)
    for _ in range(2):
        sim.step()
    assert len(checked) > 4 and 0 < min(checked) < sim.store.n


def test_substeps_keep_the_last_sort_until_particles_drift(tmp_path, monkeypatch):
    """Between sorts a cycle's substeps refit the tree: fewer sorts, and the run is that
    of sorting at every substep up to the order of the sums (Sedov, five levels)."""
    import parsph.integrate.block as block

    def run(resort, out):
        sorts = []
        original = Simulation.sort_and_build

        def counted(sim):
            sorts.append(1)
            original(sim)

        monkeypatch.setattr(block, "RESORT_DRIFT", resort)
        monkeypatch.setattr(Simulation, "sort_and_build", counted)
        sim, e0, e1, *_ = _run_to("sedov", ["initial.n=12", "run.t_end=0.01",
                                            "integrator.block_levels=5"], out)
        order = np.argsort(sim.store["id"])
        return len(sorts), sim.store["pos"][order], e1["E_tot"]

    kept = block.RESORT_DRIFT
    n_every, pos_every, e_every = run(-1.0, tmp_path / "every")
    n_kept, pos_kept, e_kept = run(kept, tmp_path / "kept")
    assert n_kept < 0.5 * n_every, (n_kept, n_every)
    assert np.max(np.abs(pos_kept - pos_every)) < 1e-9
    assert abs(e_kept / e_every - 1.0) < 1e-9


def test_a_periodic_wrap_is_reported():
    """A wrapped particle would stretch its leaf across the box: the drift re-sorts."""
    from parsph.engine.order import Ordering
    from parsph.parallel import Domain
    from parsph.timers import Timers

    order = Ordering(load_scene("box"), Domain(MPI.COMM_SELF), Timers())
    lo, size = order.box_lo[0], order.period[0]
    pos = np.full((3, 3), lo + 0.5 * size)
    assert not order.wrap_periodic(pos)
    pos[1, 0] = lo + 1.25 * size
    assert order.wrap_periodic(pos) and abs(pos[1, 0] - (lo + 0.25 * size)) < 1e-12
