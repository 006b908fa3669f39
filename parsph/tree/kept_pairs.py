"""One candidate gather for both neighbour searches of an evaluation: the exact
k-th-neighbour distances keep, for each target, its candidates within a grown
pair reach of last step's smoothing lengths (with their squared distances), and
the neighbour lists are then a filter of those kept pairs with the new h.

The k-th distance pass already gathers each group's candidates and computes
every distance; the list pass used to gather and compute them all again. Kept
pairs make the second pass a filter of about 60 entries per particle instead of
a tree walk and about 300 distances. The lists are those of
:func:`parsph.tree.neighbour_lists.group_neighbour_lists` bit for bit (the same
distance bits, the same test, key order), provided no h grew past the kept
reach: the caller checks that and otherwise runs the full list search.

Kept for target i: every candidate j with d_ij^2 < max(guess_i^2, rr_ij^2),
rr_ij = grow half (hp_i + hp_j + spread |hp_i - hp_j|), hp the h of the last
step, guess_i the radius of the k-th search. Target i itself is kept (d = 0):
its k-th *other* neighbour is the (k+1)-th smallest kept distance.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from parsph.tree.groups import (ALL_ROWS, GROUP_SIZE, LOOSE, RUN, ZERO, any_active,
                                candidate_distances2, copy_coordinates, gather_candidates,
                                group_box, groups_of_range, row_on, run_candidates, YES)
from parsph.tree.neighbour_lists import close_up
from parsph.tree.search import kth_of_row
from parsph.tree.selection import select_near


@njit(cache=True)
def group_kth_keeping(pos, hp, lo, hi, k, guess, half, grow, spread, start, end, nxt, leaf, box_lo,
                      box_hi, hmax, period, out, cand, active, kstart, kend, kidx, kd2, skin,
                      select):
    """out[i - lo] = the k-th-neighbour distance of target i (exact, as
    :func:`parsph.tree.search.group_kth_distance`), and i's kept pairs in
    kidx/kd2[kstart[i - lo]:kend[i - lo]]. hmax: the tree's node maxima of hp.
    Returns the entries kept, -1 if kidx is full, -2 if ``cand`` is. (skin > 0 and
    select NO: the skin lists of :mod:`parsph.tree.skin_lists`; else 0.0 and YES.)"""
    if k > pos.shape[0] - 1 or k <= 0:
        return -3  # degenerate: the caller takes the plain search
    groups = groups_of_range(leaf, start, end, nxt, lo, hi, GROUP_SIZE)
    return _keep_of_groups(groups, ZERO, groups.size, pos, hp, lo, hi, k, guess, half * grow,
                           spread, start, end, nxt, leaf, box_lo, box_hi, hmax, period, out, cand,
                           active, kstart, kend, kidx, kd2, ZERO, kidx.size, skin, select)


@njit(cache=True, parallel=True)
def group_kth_keeping_threaded(chunks, pos, hp, lo, hi, k, guess, half, grow, spread, start, end,
                               nxt, leaf, box_lo, box_hi, hmax, period, out, cand, active, kstart,
                               kend, kidx, kd2, skin, select):
    """:func:`group_kth_keeping` with the groups cut into ``chunks`` runs served by
    numba threads at once, each keeping into its own share of kidx (in proportion
    to its particles): the same distances and kept pairs. Same returns (-1 also
    when one share is full)."""
    if k > pos.shape[0] - 1 or k <= 0:
        return -3
    groups = groups_of_range(leaf, start, end, nxt, lo, hi, GROUP_SIZE)
    ng = groups.size
    n = max(hi - lo, 1)
    stop = np.empty(chunks, np.int64)
    for c in prange(chunks):
        g0, g1 = c * ng // chunks, (c + 1) * ng // chunks
        first = max(start[groups[g0]], lo) - lo if g0 < ng else hi - lo
        last = max(start[groups[g1]], lo) - lo if g1 < ng else hi - lo
        stop[c] = _keep_of_groups(groups, g0, g1, pos, hp, lo, hi, k, guess, half * grow, spread,
                                  start, end, nxt, leaf, box_lo, box_hi, hmax, period, out,
                                  np.empty_like(cand), active, kstart, kend, kidx, kd2,
                                  kidx.size * first // n, kidx.size * last // n, skin, select)
    return stop.min() if stop.min() < 0 else stop.sum()


@njit(cache=True)
def _keep_of_groups(groups, g0, g1, pos, hp, lo, hi, kk, guess, coef, spread, start, end, nxt,
                    leaf, box_lo, box_hi, hmax, period, out, cand, active, kstart, kend, kidx,
                    kd2, m0, cap, skin, select):
    """The k-th distances and kept pairs of the targets in groups g0..g1-1, kept into
    kidx[m0:cap]. Returns the entries kept, -1 if kidx[:cap] is full, -2 if cand is.
    skin > 0, select NO: the skin lists of :mod:`parsph.tree.skin_lists` (the reach
    grown by skin (h_i + h_j)), and no k-th distances."""
    buf = np.empty(cand.size)
    heap = np.empty(cand.size)
    cpos = np.empty((3, cand.size))
    ch = np.empty(cand.size)
    d2 = np.empty(cand.size)
    gd2 = np.empty(cand.size)
    flag = np.empty(cand.size, np.int64)
    band = np.empty(cand.size)
    glo = np.empty(3)
    ghi = np.empty(3)
    rlo = np.empty(3)
    rhi = np.empty(3)
    rcand = np.empty_like(cand)
    rcpos = np.empty((3, cand.size))
    rch = np.empty(cand.size)
    m = m0
    for g in range(g0, g1):
        gnode = groups[g]
        a = max(start[gnode], lo)
        b = min(end[gnode], hi)
        for i in range(a, b):
            kstart[i - lo] = m
            kend[i - lo] = m
        if not any_active(active, a - lo, b - lo):
            continue
        hg = group_box(pos, hp, ZERO, active, a, b, lo, glo, ghi)
        rg = group_box(pos, guess, lo, active, a, b, lo, glo, ghi)
        # every particle within rg of the group (the k-th search) and within the kept
        # pair reach of one of its targets
        nc = gather_candidates(glo, ghi, rg, coef, hg, hmax, start, end, nxt, leaf, box_lo,
                               box_hi, period, cand, spread, YES, skin)
        if nc < 0:
            return -2
        copy_coordinates(pos, cand, nc, cpos)
        for c in range(nc):
            ch[c] = hp[cand[c]]
        loose = nc > LOOSE * kk
        for r0 in range(a, b, RUN if loose else b - a):
            r1 = min(r0 + RUN, b) if loose else b
            rr, cs, ps, hs, ns = rg, cand, cpos, ch, nc
            if loose:  # the candidates near this run's rows alone
                rr = group_box(pos, guess, lo, active, r0, r1, lo, rlo, rhi)
                if rr == 0.0:
                    continue  # no active row in this run
                hr = group_box(pos, hp, ZERO, active, r0, r1, lo, rlo, rhi)
                ns = run_candidates(cpos, cand, ch, nc, rlo, rhi, rr, coef, hr, spread, skin,
                                    period, flag, rcand, rcpos, rch)
                cs, ps, hs = rcand, rcpos, rch
            for i in range(r0, r1):
                if not row_on(active, i - lo):
                    continue
                candidate_distances2(pos, i, ps, ns, period, d2)
                if m + ns > cap:
                    return -1
                m1 = keep_row(d2, cs, hs, ns, hp[i], guess[i - lo], coef, spread, skin, kidx, kd2,
                           m, flag)
                kstart[i - lo], kend[i - lo] = m, m1
                if select:
                    out[i - lo] = _kth_of_kept(pos, i, lo, kk, guess, kd2, m, m1, d2, cs, ns, rr,
                                               cand, cpos, nc, rg, start, end, nxt, leaf,
                                               box_lo, box_hi, period, buf, band, heap, flag,
                                               gd2)
                m = m1
    return m - m0


@njit(cache=True, inline="always")
def _kth_of_kept(pos, i, lo, kk, guess, kd2, m, m1, d2, cand, nc, rr, gcand, gcpos, gnc, rg,
                 start, end, nxt, leaf, box_lo, box_hi, period, buf, band, heap, flag,
                 gd2) -> float:
    """The k-th distance of target i from its kept pairs kd2[m:m1], which hold every
    particle within guess_i: their (k+1)-th smallest distance (i itself is the first)
    is exact when it lies inside guess_i; otherwise as the plain search."""
    g = guess[i - lo]
    v = select_near(kd2[m:m1], m1 - m, kk, g, band, heap) if m1 - m > kk else np.inf
    if v < g * g:
        return np.sqrt(v)
    return kth_of_row(pos, i, lo, kk, guess, d2, cand, nc, rr, gcand, gcpos, gnc, rg, start, end,
                      nxt, leaf, box_lo, box_hi, period, buf, band, heap, flag, gd2)


@njit(cache=True, inline="always")
def keep_row(d2, cand, ch, nc, h_i, guess, coef, spread, skin, kidx, kd2, m, flag) -> int:
    """Append the candidates within max(guess, coef (h_i + h_j + spread |h_i - h_j|))
    + skin (h_i + h_j) to kidx/kd2 from m on (branch-free); returns the new end. (With
    skin 0 the test is d^2 < guess^2 or d^2 < reach^2: the square of the larger is the
    larger square, bit for bit.) An empty kd2 keeps no distances (the skin lists)."""
    for c in range(nc):  # the tests first, in vector lanes
        rr = max(guess, coef * (h_i + ch[c] + spread * abs(h_i - ch[c]))) + skin * (h_i + ch[c])
        flag[c] = d2[c] < rr * rr
    if kd2.size == 0:
        for c in range(nc):
            kidx[m] = cand[c]
            m += flag[c]
        return m
    for c in range(nc):
        kidx[m] = cand[c]
        kd2[m] = d2[c]
        m += flag[c]
    return m


@njit(cache=True)
def lists_from_kept(h, lo, hi, half, spread, kstart, kend, kidx, kd2, off, idx, active):
    """The neighbour lists of :func:`parsph.tree.neighbour_lists.group_neighbour_lists`
    (r_ij < half (h_i + h_j + spread |h_i - h_j|), self included) from the kept pairs.
    Returns the entry count, or -1 if ``idx`` is full."""
    m = _filter(h, lo, ZERO, hi - lo, half, spread, kstart, kend, kidx, kd2, off, idx, active,
                ZERO, idx.size)
    if m >= 0:
        off[hi - lo] = m
    return m


@njit(cache=True, parallel=True)
def lists_from_kept_threaded(chunks, h, lo, hi, half, spread, kstart, kend, kidx, kd2, off, idx,
                             active):
    """:func:`lists_from_kept` over ``chunks`` runs of rows at once, each into its own
    share of ``idx``, closed up after: the same lists."""
    n = hi - lo
    first = np.empty(chunks + 1, np.int64)
    for c in range(chunks + 1):
        first[c] = c * n // chunks
    share = np.empty(chunks + 1, np.int64)
    for c in range(chunks + 1):
        share[c] = idx.size * first[c] // max(n, 1)
    stop = np.empty(chunks, np.int64)
    for c in prange(chunks):
        stop[c] = _filter(h, lo, first[c], first[c + 1], half, spread, kstart, kend, kidx, kd2,
                          off, idx, active, share[c], share[c + 1])
    return close_up(chunks, first, share, stop, off, idx, n)


@njit(cache=True)
def _filter(h, lo, r0, r1, half, spread, kstart, kend, kidx, kd2, off, idx, active, m, cap):
    """The lists of rows r0..r1-1 (lo + row: the store row), appended to idx[m:cap]."""
    for r in range(r0, r1):
        off[r] = m
        if not row_on(active, r):
            continue
        a, b = kstart[r], kend[r]
        if m + b - a > cap:
            return -1
        h_i = h[lo + r]
        for e in range(a, b):
            j = kidx[e]
            rr = half * (h_i + h[j] + spread * abs(h_i - h[j]))
            idx[m] = j
            m += 1 if kd2[e] < rr * rr else 0
    return m


#: the kept pair reach, in last step's h: the lists can be filtered from the kept pairs
#: when no h grew by more than FIT (the gap to GROW dwarfs any rounding)
GROW = 1.05
FIT = 1.04


class KeptPairs:
    """The kept pairs of one evaluation's own rows, in buffers reused from one
    evaluation to the next (they grow when full)."""

    def __init__(self, n: int) -> None:
        self.kstart = np.empty(n, np.int64)
        self.kend = np.empty(n, np.int64)
        # 12 bytes a kept pair (rows of one rank fit 32 bits), about 60 pairs a particle
        self.kidx = np.empty(max(64 * n, 64), np.int32)
        self.kd2 = np.empty(self.kidx.size)
        self.hp: np.ndarray | None = None  # the h of the own rows they were kept with

    def fit(self, n: int) -> "KeptPairs":
        """These buffers, or new ones if there are more than n rows now."""
        return self if self.kstart.size >= n else KeptPairs(n)

    def grow(self) -> None:
        self.kidx = np.empty(2 * self.kidx.size, np.int32)
        self.kd2 = np.empty(self.kidx.size)

    def serves(self, h_own: np.ndarray) -> bool:
        """Whether the lists for the smoothing lengths h_own can be filtered from here."""
        return self.hp is not None and self.hp.size == h_own.size and \
            bool(np.all(h_own <= FIT * self.hp))


def warm_kernels() -> None:
    """Compile the kernels above, and the plain searches they stand in for, on a tiny
    set: which of the two a run takes depends on how its h moves, so a short warm-up
    run may not reach every kernel. (All rows and a block-step subset share one
    compiled kernel: the flags are ALL_ROWS or an array of the same type.)"""
    from parsph.tree.morton import morton_keys, sort_order
    from parsph.tree.neighbour_lists import group_neighbour_lists
    from parsph.tree.octree import build_tree
    from parsph.tree.search import group_kth_distance

    n = 80
    pos = np.random.default_rng(0).uniform(size=(n, 3))
    keys = morton_keys(pos, np.zeros(3), 1.0)
    order = sort_order(keys, np.arange(n))
    pos = pos[order]
    t = build_tree(keys[order], pos, 8)
    h = np.full(n, 0.15)
    t.set_hmax(h)
    active = ALL_ROWS
    kept = KeptPairs(n)
    out = np.empty(n)
    group_kth_keeping(pos, h, 0, n, 8, 2.1 * h, 1.0, GROW, 0.0, t.start, t.end, t.next,
                      t.leaf, t.box_lo, t.box_hi, t.hmax, np.zeros(3), out,
                      np.empty(n, np.int64), active, kept.kstart, kept.kend, kept.kidx,
                      kept.kd2, 0.0, YES)
    lists_from_kept(h, 0, n, 1.0, 0.0, kept.kstart, kept.kend, kept.kidx, kept.kd2,
                    np.empty(n + 1, np.int64), np.empty(n * n, np.int32), active)
    group_kth_distance(pos, 0, n, 8, 2.1 * h, t.start, t.end, t.next, t.leaf, t.box_lo,
                       t.box_hi, np.zeros(3), out, np.empty(n, np.int64), active)
    group_neighbour_lists(pos, h, 0, n, 2.0, t.start, t.end, t.next, t.leaf, t.box_lo,
                          t.box_hi, t.hmax, np.zeros(3), np.empty(n + 1, np.int64),
                          np.empty(n * n, np.int32), np.empty(n, np.int64), active, 0.0)
