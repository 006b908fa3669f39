"""Exact k-th-neighbour distances (the smoothing-length searches) and radius
counts: a max-heap search per particle, a search from a radius guess, and one
candidate gather per walk group with a bounded-heap selection (serial and threaded).

Every walk visits particles in key order (see ``octree``). The walk groups
live in :mod:`parsph.tree.groups` and the neighbour lists in
:mod:`parsph.tree.neighbour_lists`; their names are re-exported here for
callers that import them from this module.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from parsph.tree.groups import (GROUP_SIZE, LOOSE, NO, RUN, ZERO, any_active, candidate_distances2,
                                copy_coordinates, gather_candidates, group_box, groups_of_range,
                                row_on, run_candidates)
from parsph.tree.groups import list_minimum, walk_groups  # noqa: F401  (re-exported)
from parsph.tree.neighbour_lists import (compact_lists, group_neighbour_lists,  # noqa: F401
                                         group_neighbour_lists_threaded)
from parsph.tree.octree import box_dist2, pair_dist2
from parsph.tree.selection import _heapify, _sift_down, select_kth, select_near

#: the radius growth of a search that found fewer than k candidates
WIDEN = 1.3


@njit(cache=True)
def kth_neighbour_distance(pos, targets, k, start, end, nxt, leaf, box_lo, box_hi, period, out):
    """out[t] = distance from particle targets[t] to its k-th nearest *other* particle.

    Exact: a bounded max-heap of the k smallest squared distances, seeded with
    the k particles nearest in key order (a good first bound), then a tree walk
    that skips nodes farther than the current k-th distance. Ties do not change
    the k-th distance. The caller clamps k to the number of other particles in
    the whole set (N - 1); if this (local) array holds fewer, every distance is
    inf: not decidable here (a rank then imports more ghosts).
    """
    n = pos.shape[0]
    kk = k
    if kk > n - 1:
        out[:] = np.inf
        return
    heap = np.empty(max(kk, 1))
    nn = start.size
    for t in range(targets.size):
        i = targets[t]
        if kk <= 0:
            out[t] = 0.0
            continue
        wlo = min(max(i - kk // 2, 0), n - kk - 1)
        whi = wlo + kk + 1  # the window holds i and kk others
        m = 0
        for j in range(wlo, whi):
            if j != i:
                heap[m] = pair_dist2(pos, i, j, period)
                m += 1
        _heapify(heap, kk)
        x0, x1, x2 = pos[i, 0], pos[i, 1], pos[i, 2]
        node = 0
        while node < nn:
            if box_dist2(x0, x1, x2, box_lo, box_hi, node, period) >= heap[0]:
                node = nxt[node]
            elif leaf[node]:
                for j in range(start[node], end[node]):
                    if j >= wlo and j < whi:
                        continue
                    d2 = pair_dist2(pos, i, j, period)
                    if d2 < heap[0]:
                        heap[0] = d2
                        _sift_down(heap, kk)
                node = nxt[node]
            else:
                node += 1
        out[t] = np.sqrt(heap[0])


@njit(cache=True)
def count_within(pos, targets, radius, start, end, nxt, leaf, box_lo, box_hi, period, out):
    """out[t] = number of other particles with distance < radius[t] from targets[t]."""
    nn = start.size
    for t in range(targets.size):
        i = targets[t]
        r2 = radius[t] * radius[t]
        x0, x1, x2 = pos[i, 0], pos[i, 1], pos[i, 2]
        c = 0
        node = 0
        while node < nn:
            if box_dist2(x0, x1, x2, box_lo, box_hi, node, period) >= r2:
                node = nxt[node]
            elif leaf[node]:
                for j in range(start[node], end[node]):
                    if j != i and pair_dist2(pos, i, j, period) < r2:
                        c += 1
                node = nxt[node]
            else:
                node += 1
        out[t] = c


@njit(cache=True)
def kth_neighbour_distance_guess(pos, targets, k, guess, start, end, nxt, leaf, box_lo, box_hi,
                                 period, out):
    """As :func:`kth_neighbour_distance`, starting from a radius guess per target
    (last step's 2h): gather the candidates within the radius, and if there are
    at least k, the k-th smallest is exact; otherwise widen and repeat.
    Returns the number of targets that needed more than one pass (k clamped
    by the caller as in :func:`kth_neighbour_distance`)."""
    n = pos.shape[0]
    kk = k
    if kk > n - 1:
        out[:] = np.inf
        return 0
    cap = max(8 * kk, 512)
    buf = np.empty(cap)
    heap = np.empty(cap)
    nn = start.size
    retries = 0
    for t in range(targets.size):
        i = targets[t]
        if kk <= 0:
            out[t] = 0.0
            continue
        x0, x1, x2 = pos[i, 0], pos[i, 1], pos[i, 2]
        r = guess[t] if guess[t] > 0.0 else 1e-300
        while True:
            if not r < np.inf:  # a NaN or infinite position or guess: give NaN, never spin
                break
            r2 = r * r
            m = np.int64(0)  # not a literal 0: select_kth compiles once
            node = 0
            while node < nn and m < cap:
                if box_dist2(x0, x1, x2, box_lo, box_hi, node, period) >= r2:
                    node = nxt[node]
                elif leaf[node]:
                    for j in range(start[node], end[node]):
                        if j != i:
                            d2 = pair_dist2(pos, i, j, period)
                            if d2 < r2 and m < cap:
                                buf[m] = d2
                                m += 1
                    node = nxt[node]
                else:
                    node += 1
            if m >= cap:
                r *= 0.75  # far too many candidates: shrink
            elif m < kk:
                r *= WIDEN if m > 0 else 2.0
            else:
                break
            retries += 1
        out[t] = np.sqrt(select_kth(buf, m, kk - 1, heap)) if r < np.inf else np.nan
    return retries


@njit(cache=True)
def group_kth_distance(pos, lo, hi, k, guess, start, end, nxt, leaf, box_lo, box_hi, period,
                       out, cand, active):
    """Exact k-th-neighbour distances of targets lo..hi-1 from radius guesses
    (last step's kernel supports): one gather per group with its largest guess;
    a particle with fewer than k candidates inside its own guess takes the group's
    largest, and with fewer inside that too falls back to the single-particle search.
    Returns -2 if ``cand`` is too small (k clamped by the caller as in
    :func:`kth_neighbour_distance`). active: ALL_ROWS, or a flag per target: groups without
    a flagged target are skipped (out keeps its values)."""
    if k > pos.shape[0] - 1:
        out[:] = np.inf
        return 0
    groups = groups_of_range(leaf, start, end, nxt, lo, hi, GROUP_SIZE)
    return _kth_of_groups(groups, ZERO, groups.size, pos, lo, hi, k, guess, start, end, nxt, leaf,
                          box_lo, box_hi, period, out, cand, active)


@njit(cache=True, parallel=True)
def group_kth_distance_threaded(chunks, pos, lo, hi, k, guess, start, end, nxt, leaf, box_lo,
                                box_hi, period, out, cand, active):
    """:func:`group_kth_distance` with the groups cut into ``chunks`` runs that numba
    threads serve at once (each particle's answer is its own: the same bits)."""
    if k > pos.shape[0] - 1:
        out[:] = np.inf
        return 0
    groups = groups_of_range(leaf, start, end, nxt, lo, hi, GROUP_SIZE)
    ng = groups.size
    status = np.empty(chunks, np.int64)
    for c in prange(chunks):
        status[c] = _kth_of_groups(groups, c * ng // chunks, (c + 1) * ng // chunks, pos, lo, hi,
                                   k, guess, start, end, nxt, leaf, box_lo, box_hi, period, out,
                                   np.empty_like(cand), active)
    return status.min()


@njit(cache=True)
def _kth_of_groups(groups, g0, g1, pos, lo, hi, kk, guess, start, end, nxt, leaf, box_lo, box_hi,
                   period, out, cand, active):
    """The k-th distances of the targets in groups g0..g1-1; 0, or -2 if ``cand`` is full."""
    buf = np.empty(cand.size)
    heap = np.empty(cand.size)
    cpos = np.empty((3, cand.size))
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
    ch = np.zeros(cand.size)  # no h reach here: the radius guesses alone
    no_h = np.zeros(box_lo.shape[0])
    rch = np.empty(cand.size)
    for g in range(g0, g1):
        gnode = groups[g]
        a = max(start[gnode], lo)
        b = min(end[gnode], hi)
        if not any_active(active, a - lo, b - lo):
            continue
        if kk <= 0:
            for i in range(a, b):
                out[i - lo] = 0.0
            continue
        rg = group_box(pos, guess, lo, active, a, b, lo, glo, ghi)
        nc = gather_candidates(glo, ghi, rg, 0.0, 0.0, no_h, start, end, nxt, leaf, box_lo,
                               box_hi, period, cand, 0.0, NO, 0.0)
        if nc < 0:
            return -2
        copy_coordinates(pos, cand, nc, cpos)
        loose = nc > LOOSE * kk
        for r0 in range(a, b, RUN if loose else b - a):
            r1 = min(r0 + RUN, b) if loose else b
            rr, cs, ps, ns = rg, cand, cpos, nc
            if loose:  # the candidates near this run's rows alone
                rr = group_box(pos, guess, lo, active, r0, r1, lo, rlo, rhi)
                if rr == 0.0:
                    continue  # no active row in this run
                ns = run_candidates(cpos, cand, ch, nc, rlo, rhi, rr, 0.0, 0.0, 0.0, 0.0, period,
                                    flag, rcand, rcpos, rch)
                cs, ps = rcand, rcpos
            for i in range(r0, r1):
                if not row_on(active, i - lo):
                    continue
                candidate_distances2(pos, i, ps, ns, period, d2)
                out[i - lo] = kth_of_row(pos, i, lo, kk, guess, d2, cs, ns, rr, cand, cpos, nc,
                                         rg, start, end, nxt, leaf, box_lo, box_hi, period, buf,
                                         band, heap, flag, gd2)
    return 0


@njit(cache=True)
def kth_of_row(pos, i, lo, kk, guess, d2, cand, nc, rr, gcand, gcpos, gnc, rg, start, end, nxt,
               leaf, box_lo, box_hi, period, buf, band, heap, flag, gd2) -> float:
    """The k-th distance of target i from the squared distances d2 to its nc candidates,
    which hold every particle within rr of it: those within its own guess, else those
    within rr; short of k there, from its group's gather (gcand, coordinates gcpos:
    every particle within rg >= rr; the same set when gnc == nc; gd2 scratch); else a
    search of its own."""
    m = _within(d2, cand, nc, i, guess[i - lo], buf, flag)
    if m < kk and guess[i - lo] < rr:
        # the largest guess of the group (or run) settles most particles short of k
        m = _within(d2, cand, nc, i, rr, buf, flag)
    if m < kk and gnc > nc:
        # a run's candidates (the rows of a loose group): the group's larger gather settles
        # most of the rest, for a fraction of the cost of a search from the root
        candidate_distances2(pos, i, gcpos, gnc, period, gd2)
        d2, cand, nc, rr = gd2, gcand, gnc, rg
        m = _within(d2, cand, nc, i, rr, buf, flag)
    if m >= kk:
        return np.sqrt(select_near(buf, m, kk - 1, guess[i - lo], band, heap))
    # rare: the outskirts of a set, fewer than kk within rr. The kk-th nearest of all
    # the candidates bounds the answer: a search to that bound settles it in one walk,
    # smaller than one from WIDEN rr (half the time in a Plummer sphere)
    res = np.empty(1)
    r0 = np.array([WIDEN * max(rr, guess[i - lo])])
    m = _within(d2, cand, nc, i, np.inf, buf, flag)
    if m >= kk:
        r0[0] = np.sqrt(select_kth(buf, m, kk - 1, heap)) * (1.0 + 1e-12)
    kth_neighbour_distance_guess(pos, np.array([i]), kk, r0, start, end, nxt, leaf, box_lo,
                                 box_hi, period, res)
    return res[0]


@njit(cache=True, inline="always")
def _within(d2, cand, nc, i, radius, buf, flag) -> int:
    """buf[:m] = the squared distances d2 of the candidates other than i closer than
    ``radius``; returns m. The tests run first, in vector lanes (into ``flag``), then a
    branch-free compaction: a mispredicted branch per candidate costs more."""
    r2 = radius * radius
    for c in range(nc):
        flag[c] = (d2[c] < r2) & (cand[c] != i)
    m = np.int64(0)  # not a literal 0 (see select_kth)
    for c in range(nc):
        buf[m] = d2[c]
        m += flag[c]
    return m
