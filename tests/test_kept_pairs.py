"""The k-th search that keeps its candidate pairs, and the lists filtered from them,
give the bits of the two full searches: on random and clustered sets, open and
periodic, pair-mean and grad-h reach, all or some rows active, serial and
threaded; and a run that filters its lists ends with the same bits as one that
searches them afresh."""
import numpy as np
import pytest

from parsph.tree.groups import ALL_ROWS, YES
from parsph.tree.kept_pairs import (GROW, KeptPairs, group_kth_keeping,
                                    group_kth_keeping_threaded, lists_from_kept,
                                    lists_from_kept_threaded)
from parsph.tree.search import group_kth_distance, group_neighbour_lists
from parsph.tree.selection import select_near
from test_tree import prepare, sets


def _searches(pos, t, h, guess, k, period, spread, active):
    """The plain k-th distances and the plain lists (for new smoothing lengths h)."""
    n = pos.shape[0]
    d = np.zeros(n)
    assert group_kth_distance(pos, 0, n, k, guess, t.start, t.end, t.next, t.leaf, t.box_lo,
                              t.box_hi, period, d, np.empty(n, np.int64), active) == 0
    t.set_hmax(h)
    off = np.empty(n + 1, np.int64)
    idx = np.empty(n * n, np.int64)
    m = group_neighbour_lists(pos, h, 0, n, 2.0, t.start, t.end, t.next, t.leaf, t.box_lo,
                              t.box_hi, t.hmax, period, off, idx, np.empty(n, np.int64), active,
                              spread)
    return d, off, idx[:m]


def _kept(pos, t, hp, h, guess, k, period, spread, active, chunks):
    n = pos.shape[0]
    kept = KeptPairs(n)
    kept.kidx = np.empty(64, np.int32)  # far too small: the loop must grow it
    kept.kd2 = np.empty(64)
    t.set_hmax(hp)
    d = np.zeros(n)
    args = (pos, hp, 0, n, k, guess, 1.0, GROW, spread, t.start, t.end, t.next, t.leaf,
            t.box_lo, t.box_hi, t.hmax, period, d, np.empty(n, np.int64), active, kept.kstart,
            kept.kend)
    while (m := (group_kth_keeping(*args, kept.kidx, kept.kd2, 0.0, YES) if chunks == 1 else
                 group_kth_keeping_threaded(chunks, *args, kept.kidx, kept.kd2, 0.0, YES))) == -1:
        kept.grow()
    assert m > 0
    off = np.empty(n + 1, np.int64)
    idx = np.empty(n * n, np.int64)
    largs = (h, 0, n, 1.0, spread, kept.kstart, kept.kend, kept.kidx, kept.kd2, off, idx, active)
    m = lists_from_kept(*largs) if chunks == 1 else lists_from_kept_threaded(chunks, *largs)
    return d, off, idx[:m]


@pytest.mark.parametrize("kind", ["random", "clustered"])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("spread", [0.0, 1.0])
@pytest.mark.parametrize("some_active", [False, True])
def test_kept_pairs_give_the_bits_of_both_searches(kind, periodic, spread, some_active):
    pos = sets()[kind]
    if periodic:
        pos = np.mod(pos, 1.0)
    pos, t = prepare(pos)
    n = pos.shape[0]
    period = np.ones(3) if periodic else np.zeros(3)
    rng = np.random.default_rng(11)
    hp = rng.uniform(0.01, 0.05, n)
    # new h from 10% smaller to just under the kept reach; guesses too small for some
    h = hp * rng.uniform(0.9, 1.039, n)
    guess = 2.1 * hp * rng.choice([0.5, 1.0, 1.0, 1.0], n)
    active = (rng.uniform(size=n) < 0.3).astype(np.uint8) if some_active else ALL_ROWS
    # k = 3: most groups gather more than LOOSE * k candidates and serve runs of rows
    for k in (3, 20):
        d0, off0, idx0 = _searches(pos, t, h, guess, k, period, spread, active)
        for chunks in (1, 7):
            d1, off1, idx1 = _kept(pos, t, hp, h, guess, k, period, spread, active, chunks)
            assert np.array_equal(d0, d1)
            assert np.array_equal(off0, off1) and np.array_equal(idx0, idx1)


def test_kept_pairs_serve_only_h_within_their_reach():
    kept = KeptPairs(3)
    kept.hp = np.array([1.0, 2.0, 3.0])
    assert kept.serves(np.array([1.0, 2.0, 3.0]))
    assert kept.serves(np.array([0.5, 2.07, 3.1]))
    assert not kept.serves(np.array([1.0, 2.09, 3.0]))
    assert not kept.serves(np.array([1.0, 2.0]))  # other rows


def test_select_near_is_exact_inside_and_outside_its_band():
    rng = np.random.default_rng(2)
    heap, band = np.empty(400), np.empty(400)
    for m in (1, 2, 10, 58, 300):
        a = rng.uniform(size=m)
        a[rng.integers(0, m, m // 3)] = a[0]  # ties
        for k in {k for k in (0, 1, m // 2, m - 2, m - 1) if 0 <= k < m}:
            want = np.sort(a)[k]
            # inside the narrow band, inside the wide one only, outside both, far off
            near = np.sqrt(want) * 1.05 * np.array([1.0, 1.003, 0.99, 1.015, 1.03])
            for guess in list(near) + [0.1, 2.0]:
                assert select_near(a.copy(), m, k, guess, band, heap) == want
    # squared distances of a uniform density, last step's answer far off: the band
    # around the estimate from the count inside the guess holds the answer
    for m, k in ((60, 49), (300, 49), (80, 10)):
        r2 = rng.uniform(size=m) ** (2 / 3)
        want = np.sort(r2)[k]
        for guess in (1.0, 1.2, 0.9 * np.sqrt(want)):
            assert select_near(r2.copy(), m, k, guess, band, heap) == want


def _final_fields(name, sets_, keep, monkeypatch, tmp_path):
    import parsph.physics.neighbours as nb
    import parsph.physics.smoothing as sm
    from parsph.prepare import simulation
    from parsph.scene import load_scene

    used = {"kept": 0, "searched": 0}
    filtered = nb._lists_from_kept

    def counted(*args):
        m = filtered(*args)
        used["kept" if m >= 0 else "searched"] += 1
        return m
    monkeypatch.setattr(nb, "_lists_from_kept", counted)
    if not keep:
        monkeypatch.setattr(sm, "_kept_distances", lambda *args: False)
    scene = load_scene(name, sets_ + ["run.snapshots=false", "run.t_end=1e9"])
    sim = simulation(scene, comm=None, out_dir=str(tmp_path / str(keep)), quiet=True)
    sim.initialise()
    for _ in range(12):
        sim.step()
    monkeypatch.undo()
    return {f: sim.store[f].copy() for f in ("pos", "vel", "u", "h", "rho")}, used


@pytest.mark.parametrize("name,sets_,searched", [
    ("box", ["initial.n=12"], 0),
    # block steps: h of newly active particles jumps, some evaluations search afresh
    ("sedov", ["initial.n=10", "integrator.block_levels=3"], 1),
])
def test_a_run_with_kept_pairs_keeps_every_bit(name, sets_, searched, monkeypatch, tmp_path):
    kept, used = _final_fields(name, sets_, True, monkeypatch, tmp_path)
    plain, unused = _final_fields(name, sets_, False, monkeypatch, tmp_path)
    assert used["kept"] > 5 and unused["kept"] == 0
    assert (used["searched"] > 0) == (searched > 0)
    for f in kept:
        assert np.array_equal(kept[f], plain[f]), f


def test_keeping_gives_nan_for_a_nan_position_never_spins():
    """As the plain search (test_tree): a NaN position ends that particle's search with
    NaN and keeps no pair of it; every other particle gets its distance."""
    pos, t = prepare(sets()["random"][:500])
    pos[7] = np.nan
    n = pos.shape[0]
    hp = np.full(n, 0.05)
    guess = np.full(n, 0.1)
    d0, _, _ = _searches(pos, t, hp, guess, 20, np.zeros(3), 0.0, ALL_ROWS)
    d1, off, idx = _kept(pos, t, hp, hp, guess, 20, np.zeros(3), 0.0, ALL_ROWS, 1)
    assert np.isnan(d1[7]) and np.array_equal(np.delete(d0, 7), np.delete(d1, 7))
    assert off[8] == off[7] and 7 not in idx
