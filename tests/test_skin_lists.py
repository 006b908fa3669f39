"""The skin lists serve the k-th search that keeps pairs with its bits: after moves
and h growth inside the skin, with the rows sorted afresh, the k-th distances and
kept pairs are those of the group search (serial and threaded, open and periodic,
pair-mean and grad-h reach); they refuse moves and growth past the skin and another
particle set; and whole runs that use them keep every bit."""
import numpy as np
import pytest

from parsph.tree import build_tree, morton_keys, sort_order
from parsph.tree.groups import ALL_ROWS, NO, YES
from parsph.tree.kept_pairs import GROW, KeptPairs, group_kth_keeping
from parsph.tree.skin_lists import (SIGMA, XI, SkinLists, kth_from_skin,
                                    kth_from_skin_threaded)
from test_tree import sets

K = 20


def _sorted(pos, ids, h):
    """The rows in key order (as every step sorts them), with their tree."""
    keys = morton_keys(pos, np.zeros(3), 1.0)
    order = sort_order(keys, ids)
    pos, ids, h = pos[order], ids[order], h[order]
    return pos, ids, h, build_tree(keys[order], pos, 8)


def _group_search(pos, h, guess, t, period, spread):
    """The k-th distances and kept pairs of the group search, as row lists."""
    n = pos.shape[0]
    kept, d = KeptPairs(n), np.zeros(n)
    kept.kidx, kept.kd2 = np.empty(200 * n, np.int32), np.empty(200 * n)
    t.set_hmax(h)
    assert group_kth_keeping(pos, h, 0, n, K, guess, 1.0, GROW, spread, t.start, t.end, t.next,
                             t.leaf, t.box_lo, t.box_hi, t.hmax, period, d,
                             np.empty(n + 1, np.int64), ALL_ROWS, kept.kstart, kept.kend,
                             kept.kidx, kept.kd2, 0.0, YES) > 0
    return d, kept


def _build(pos, ids, h, guess, t, period, spread) -> SkinLists:
    n = pos.shape[0]
    skin = SkinLists()
    vstart, vend, vidx, no_d2 = skin.buffers(n, 400 * n)
    t.set_hmax(h)
    assert group_kth_keeping(pos, h, 0, n, K, (1 + SIGMA) * guess, 1.0, (1 + SIGMA) * GROW,
                             spread, t.start, t.end, t.next, t.leaf, t.box_lo, t.box_hi, t.hmax,
                             period, np.empty(n), np.empty(n + 1, np.int64), ALL_ROWS, vstart,
                             vend, vidx, no_d2, 0.5 * XI, NO) > 0
    skin.keep_build(SkinLists.id_table(ids), ids, pos, h, guess, vstart, vend, vidx,
                    (K, 1.0, spread))
    return skin


def _from_skin(skin, pos, ids, h, guess, t, period, spread, chunks):
    n = pos.shape[0]
    rows = skin.holds(ids, pos, h, guess, period, (K, 1.0, spread))
    assert rows is not None
    kept, d = KeptPairs(n), np.zeros(n)
    kept.kidx, kept.kd2 = np.empty(200 * n, np.int32), np.empty(200 * n)
    args = (pos, h, K, guess, GROW, spread, skin.vstart, skin.vend, skin.vidx, rows[1], rows[0],
            period, d, kept.kstart, kept.kend, kept.kidx, kept.kd2, t.start, t.end, t.next,
            t.leaf, t.box_lo, t.box_hi)
    m = kth_from_skin(*args) if chunks == 1 else kth_from_skin_threaded(chunks, *args)
    assert m > 0
    return d, kept


def _kth_distance(pos, periodic):
    """Distances to the K-th nearest other particle (h that follows the density)."""
    from scipy.spatial import cKDTree

    return cKDTree(pos, boxsize=1.0 if periodic else None).query(pos, K + 1)[0][:, K]


def _same_pairs(a, b, n):
    for i in range(n):
        ka = slice(a.kstart[i], a.kend[i])
        kb = slice(b.kstart[i], b.kend[i])
        assert np.array_equal(a.kidx[ka], b.kidx[kb]) and np.array_equal(a.kd2[ka], b.kd2[kb])


@pytest.mark.parametrize("kind", ["random", "clustered"])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("spread", [0.0, 1.0])
def test_skin_lists_give_the_bits_of_the_group_search(kind, periodic, spread):
    rng = np.random.default_rng(5)
    pos0 = np.mod(sets()[kind], 1.0) if periodic else sets()[kind] * 0.98 + 0.01
    period = np.ones(3) if periodic else np.zeros(3)
    n = pos0.shape[0]
    h0 = 0.5 * _kth_distance(pos0, periodic) * rng.uniform(0.8, 1.2, n)
    pos, ids, h, t = _sorted(pos0, np.arange(n), h0)
    guess = 2.1 * h * rng.choice([0.5, 1.0, 1.0, 1.0], n)
    skin = _build(pos, ids, h, guess, t, period, spread)
    # every particle moves up to 0.9 of its allowance, h and guesses grow up to 0.9 SIGMA
    step = rng.normal(size=(n, 3))
    step *= (0.45 * XI * h * rng.uniform(size=n) / np.linalg.norm(step, axis=1))[:, None]
    grow = 1.0 + 0.9 * SIGMA * rng.uniform(size=n)
    moved = pos + step
    moved = np.mod(moved, 1.0) if periodic else moved
    pos1, ids1, h1, t1 = _sorted(moved, ids, h * grow)
    guess1 = (guess * grow)[np.argsort(ids)[ids1]]  # the build row of each row now
    assert not np.array_equal(ids1, ids)  # the rows were sorted into another order
    d0, kept0 = _group_search(pos1, h1, guess1, t1, period, spread)
    for chunks in (1, 7):
        d1, kept1 = _from_skin(skin, pos1, ids1, h1, guess1, t1, period, spread, chunks)
        assert np.array_equal(d0, d1)
        _same_pairs(kept0, kept1, n)


def test_skin_lists_refuse_moves_and_growth_past_the_skin():
    rng = np.random.default_rng(3)
    n = 500
    pos, ids, h, t = _sorted(rng.uniform(0.1, 0.9, (n, 3)), np.arange(n), np.full(n, 0.05))
    guess = 2.1 * h
    skin = _build(pos, ids, h, guess, t, np.zeros(3), 0.0)
    params = (K, 1.0, 0.0)
    assert skin.holds(ids, pos, h, guess, np.zeros(3), params) is not None
    far = pos.copy()
    far[17, 0] += 0.5 * XI * h[17] * 1.01
    assert skin.holds(ids, far, h, guess, np.zeros(3), params) is None
    grown = h.copy()
    grown[3] *= 1 + SIGMA * 1.01
    assert skin.holds(ids, pos, grown, guess, np.zeros(3), params) is None
    assert skin.holds(ids, pos, h, guess * (1 + SIGMA * 1.01), np.zeros(3), params) is None
    nan = pos.copy()
    nan[5] = np.nan
    assert skin.holds(ids, nan, h, guess, np.zeros(3), params) is None
    other = ids.copy()
    other[0] = n + 7  # a particle the lists never saw
    assert skin.holds(other, pos, h, guess, np.zeros(3), params) is None
    assert skin.holds(ids[:-1], pos[:-1], h[:-1], guess[:-1], np.zeros(3), params) is None
    assert skin.holds(ids, pos, h, guess, np.zeros(3), (K + 1, 1.0, 0.0)) is None
    # ids that cannot index a table (sparse, or repeated): no lists are built for them
    assert SkinLists.id_table(ids * 10 ** 9) is None
    assert SkinLists.id_table(np.concatenate([ids[:-1], ids[:1]])) is None
    assert np.array_equal(SkinLists.id_table(ids)[ids], np.arange(n))


def _final(name, sets_, skin, monkeypatch, tmp_path):
    import parsph.physics.smoothing as sm
    from parsph.prepare import simulation
    from parsph.scene import load_scene

    if not skin:
        monkeypatch.setattr(sm, "_skin_distances", lambda *args: False)
    scene = load_scene(name, sets_ + ["run.snapshots=false", "run.t_end=1e9"])
    sim = simulation(scene, comm=None, out_dir=str(tmp_path / str(skin)), quiet=True)
    sim.initialise()
    served = 0
    for _ in range(30):
        sim.step()
        lists = sim.ctx.skin_lists
        served += bool(lists is not None and lists.vstart is not None and lists.served)
    monkeypatch.undo()
    return {f: sim.store[f].copy() for f in ("pos", "vel", "u", "h", "rho")}, served, \
        sim.ctx.skin_lists


@pytest.mark.parametrize("name,sets_", [
    ("box", ["initial.n=12"]),
    # the blast outruns the skin: lists that do not pay pause the skin
    ("sedov", ["initial.n=10"]),
])
def test_a_run_with_skin_lists_keeps_every_bit(name, sets_, monkeypatch, tmp_path):
    with_skin, served, lists = _final(name, sets_, True, monkeypatch, tmp_path)
    plain, unserved, _ = _final(name, sets_, False, monkeypatch, tmp_path)
    assert unserved == 0 and served > 0
    if name == "box":
        assert served > 20
    else:
        assert lists.pause > 0 or lists.served < 3
    for f in with_skin:
        assert np.array_equal(with_skin[f], plain[f]), f


def test_ids_that_cannot_map_rows_pause_the_skin_without_building(tmp_path, monkeypatch):
    """Particle ids too sparse for a table (a file's ids, say): the skin lists are not
    built each evaluation only to be dropped; the run takes the group search."""
    import parsph.physics.smoothing as sm
    from parsph.prepare import simulation
    from parsph.scene import load_scene

    builds = []
    keeping = sm.group_kth_keeping
    monkeypatch.setattr(sm, "group_kth_keeping",
                        lambda *a: builds.append(a[-2]) or keeping(*a))
    scene = load_scene("box", ["initial.n=8", "run.snapshots=false", "run.t_end=1e9"])
    sim = simulation(scene, comm=None, out_dir=str(tmp_path), quiet=True)
    sim.store["id"][:] = sim.store["id"] * 10 ** 9 + 7
    sim.initialise()
    for _ in range(5):
        sim.step()
    assert sim.ctx.skin_lists.pause > 0 and sim.ctx.skin_lists.vstart is None
    assert builds and all(skin == 0.0 for skin in builds)  # the group search alone
