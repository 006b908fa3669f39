"""Morton order, tree invariants, exact k-th-neighbour h and neighbour lists
against brute force, on random and strongly clustered sets, open and periodic."""
import numpy as np
import pytest

from parsph.tree import build_tree, morton_keys, sort_order
from parsph.tree.groups import ALL_ROWS
from parsph.tree.search import (group_kth_distance, group_neighbour_lists,
                                kth_neighbour_distance, select_kth)


def clustered(n, rng):
    """A Plummer-like cluster (heavy central concentration) plus a sparse halo."""
    r = 0.05 / np.sqrt(rng.uniform(0.01, 1.0, n) ** (-2.0 / 3.0) - 1.0 + 1e-9)
    v = rng.normal(size=(n, 3))
    x = v / np.linalg.norm(v, axis=1)[:, None] * np.minimum(r, 0.45)[:, None]
    return x + 0.5


def sets():
    rng = np.random.default_rng(7)
    return {"random": rng.uniform(0, 1, (3000, 3)), "clustered": clustered(3000, rng)}


def prepare(pos, leaf_size=8):
    lo = pos.min(axis=0)
    size = float((pos.max(axis=0) - lo).max()) * (1 + 1e-12)
    keys = morton_keys(pos, lo, size)
    order = sort_order(keys, np.arange(pos.shape[0]))
    pos = pos[order]
    return pos, build_tree(keys[order], pos, leaf_size)


def brute_dist(pos, period):
    d = pos[:, None, :] - pos[None, :, :]
    for k in range(3):
        if period[k] > 0:
            d[..., k] -= period[k] * np.round(d[..., k] / period[k])
    return np.sqrt((d * d).sum(-1))


def test_tree_covers_particles_in_key_order():
    pos, t = prepare(sets()["clustered"])
    visited = []
    node = 0
    while node < t.n_nodes:
        if t.leaf[node]:
            visited.extend(range(t.start[node], t.end[node]))
            node = t.next[node]
        else:
            node += 1
    assert visited == list(range(pos.shape[0]))
    # every node's box contains its particles
    for node in range(t.n_nodes):
        p = pos[t.start[node]:t.end[node]]
        assert np.all(p >= t.box_lo[node]) and np.all(p <= t.box_hi[node])


@pytest.mark.parametrize("kind", ["random", "clustered"])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("k", [5, 50])
def test_exact_kth_neighbour(kind, periodic, k):
    pos, t = prepare(sets()[kind])
    period = np.ones(3) if periodic else np.zeros(3)
    if periodic:
        pos = np.mod(pos, 1.0)
        pos, t = prepare(pos)
    n = pos.shape[0]
    d = np.empty(n)
    kth_neighbour_distance(pos, np.arange(n), k, t.start, t.end, t.next, t.leaf, t.box_lo,
                           t.box_hi, period, d)
    dist = brute_dist(pos, period)
    np.fill_diagonal(dist, np.inf)
    expect = np.sort(dist, axis=1)[:, k - 1]
    assert np.array_equal(d, expect)
    # the definition users see: exactly k others within the support 2h = d_k (r <= 2h),
    # fewer than k strictly inside (ties at 2h are all counted as within)
    assert np.all((dist <= d[:, None]).sum(1) >= k)
    assert np.all((dist < d[:, None]).sum(1) <= k - 1)
    assert np.all((dist <= d[:, None]).sum(1) == k)  # no ties in these random sets
    # the grouped search from a guess gives the same bits, whether the guess is
    # too small or too large, or uneven (rows of a loose group short of k within their
    # run's largest guess settled from the group's gather: the clustered set, k 5)
    uneven = np.random.default_rng(3).uniform(0.3, 1.2, n)
    for scale in (0.2, 0.5, 1.3, uneven):
        d2 = np.empty(n)
        assert group_kth_distance(pos, 0, n, k, scale * d, t.start, t.end, t.next, t.leaf,
                                  t.box_lo, t.box_hi, period, d2, np.empty(20000, np.int64),
                                  ALL_ROWS) == 0
        assert np.array_equal(d2, d)


def test_kth_with_ties_on_a_lattice():
    g = (np.arange(6) + 0.5) / 6
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos, t = prepare(pos)
    d = np.empty(pos.shape[0])
    kth_neighbour_distance(pos, np.arange(pos.shape[0]), 6, t.start, t.end, t.next, t.leaf,
                           t.box_lo, t.box_hi, np.ones(3), d)
    # 6 face neighbours at one spacing: the 6th distance is exactly one spacing
    assert np.allclose(d, 1 / 6, rtol=1e-12)


@pytest.mark.parametrize("kind", ["random", "clustered"])
def test_neighbour_lists_complete_and_reciprocal(kind):
    pos, t = prepare(sets()[kind])
    n = pos.shape[0]
    rng = np.random.default_rng(3)
    h = rng.uniform(0.02, 0.08, n)
    t.set_hmax(h)
    off = np.empty(n + 1, np.int64)
    idx = np.empty(n * n, np.int64)
    m = group_neighbour_lists(pos, h, 0, n, 2.0, t.start, t.end, t.next, t.leaf, t.box_lo,
                              t.box_hi, t.hmax, np.zeros(3), off, idx, np.empty(n, np.int64),
                              ALL_ROWS)
    assert m > 0
    dist = brute_dist(pos, np.zeros(3))
    want = dist < (h[:, None] + h[None, :])
    for i in range(n):
        got = idx[off[i]:off[i + 1]]
        assert np.all(np.diff(got) > 0), "lists must come out in key order"
        assert np.array_equal(got, np.flatnonzero(want[i]))


def test_select_kth():
    rng = np.random.default_rng(1)
    for m in (1, 2, 3, 10, 57, 300):
        a = rng.uniform(size=m)
        a[rng.integers(0, m, m // 3)] = 0.5  # ties
        for k in {k for k in (0, 1, m // 2, m - 2, m - 1) if 0 <= k < m}:
            assert select_kth(a.copy(), m, k, np.empty(m)) == np.sort(a)[k]


def test_too_few_particles():
    """k clamped to N - 1 gives the farthest particle; a k this array cannot
    decide (a rank's subset of the particles) gives inf, never a wrong distance."""
    pos, t = prepare(np.random.default_rng(0).uniform(size=(4, 3)))
    d = np.empty(4)
    kth_neighbour_distance(pos, np.arange(4), 3, t.start, t.end, t.next, t.leaf, t.box_lo,
                           t.box_hi, np.zeros(3), d)
    dist = brute_dist(pos, np.zeros(3))
    assert np.allclose(d, dist.max(axis=1))
    kth_neighbour_distance(pos, np.arange(4), 50, t.start, t.end, t.next, t.leaf, t.box_lo,
                           t.box_hi, np.zeros(3), d)
    assert np.all(np.isinf(d))


@pytest.mark.parametrize("kind", ["random", "clustered"])
def test_threaded_searches_equal_serial(kind):
    """The threaded k-th distances and lists are the serial ones bit for bit, also when
    a chunk's share of the list buffer overflows (too small on purpose: -1, grow, again)."""
    from parsph.tree.search import group_kth_distance_threaded, group_neighbour_lists_threaded

    pos, t = prepare(sets()[kind])
    n = pos.shape[0]
    h = np.random.default_rng(5).uniform(0.02, 0.08, n)
    t.set_hmax(h)
    args = (t.start, t.end, t.next, t.leaf, t.box_lo, t.box_hi, t.hmax, np.zeros(3))
    off1 = np.empty(n + 1, np.int64)
    idx1 = np.empty(n * n, np.int64)
    m1 = group_neighbour_lists(pos, h, 0, n, 2.0, *args, off1, idx1, np.empty(n, np.int64),
                               ALL_ROWS)
    off2 = np.empty(n + 1, np.int64)
    idx2 = np.empty(m1 // 4, np.int64)  # far too small: the loop below must grow it
    grown = 0
    while (m2 := group_neighbour_lists_threaded(16, pos, h, 0, n, 2.0, *args, off2, idx2,
                                                np.empty(n, np.int64), ALL_ROWS)) == -1:
        idx2 = np.empty(2 * idx2.size, np.int64)
        grown += 1
    assert grown >= 2 and m2 == m1
    assert np.array_equal(off1, off2) and np.array_equal(idx1[:m1], idx2[:m2])
    guess = 2.0 * h
    d1, d2 = np.empty(n), np.empty(n)
    kargs = (t.start, t.end, t.next, t.leaf, t.box_lo, t.box_hi, np.zeros(3))
    assert group_kth_distance(pos, 0, n, 20, guess, *kargs, d1, np.empty(n, np.int64),
                              ALL_ROWS) == 0
    assert group_kth_distance_threaded(16, pos, 0, n, 20, guess, *kargs, d2,
                                       np.empty(n, np.int64), ALL_ROWS) == 0
    assert np.array_equal(d1, d2)


def test_kth_search_gives_nan_for_a_nan_position_never_spins():
    """A particle whose position turned NaN after the tree was built (a broken
    step) ends its search with NaN, for the health check to name, instead of
    widening the radius forever (it did: the run hung); every other particle
    still gets a finite distance."""
    pos, t = prepare(sets()["random"][:500])
    pos[7] = np.nan
    n = pos.shape[0]
    d = np.empty(n)
    assert group_kth_distance(pos, 0, n, 20, np.full(n, 0.1), t.start, t.end, t.next, t.leaf,
                              t.box_lo, t.box_hi, np.zeros(3), d, np.empty(20000, np.int64),
                              ALL_ROWS) == 0
    assert np.isnan(d[7])
    assert np.isfinite(np.delete(d, 7)).all()
