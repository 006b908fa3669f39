"""Symmetric neighbour lists: CSR lists of every j within the pair-mean kernel
support of i (or, for grad-h SPH, within the larger of the two supports), one
candidate gather per walk group (serial and threaded, the same lists), and their
compaction to a subset of rows.

Every walk visits particles in key order (see ``octree``), so the lists, and
every sum taken along them, come out in the canonical order.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from parsph.tree.groups import (GROUP_SIZE, NO, ZERO, any_active, candidate_distances2,
                                copy_coordinates, gather_candidates, group_box, groups_of_range,
                                row_on)

@njit(cache=True)
def compact_lists(off, idx, rows):
    """The CSR lists of ``rows`` alone (rows index ``off``), in that order."""
    out_off = np.empty(rows.size + 1, np.int64)
    m = 0
    for t in range(rows.size):
        out_off[t] = m
        m += off[rows[t] + 1] - off[rows[t]]
    out_off[rows.size] = m
    out_idx = np.empty(m, idx.dtype)
    for t in range(rows.size):
        a = off[rows[t]]
        n = off[rows[t] + 1] - a
        for k in range(n):  # a loop: a slice assignment compiles numba's shape-error text
            out_idx[out_off[t] + k] = idx[a + k]
    return out_off, out_idx


@njit(cache=True)
def group_neighbour_lists(pos, h, lo, hi, support, start, end, nxt, leaf, box_lo, box_hi, hmax,
                          period, off, idx, cand, active, spread=0.0):
    """CSR lists of every j (self included) with
    r_ij < support * ((h_i + h_j) / 2 + spread |h_i - h_j| / 2), for the contiguous targets
    lo..hi-1: spread 0 is the pair mean h_ij, spread 1 the larger of h_i and h_j (grad-h);
    either way the lists are reciprocal. One candidate gather per tree group. Returns the
    entry count, -1 if ``idx`` is full, -2 if ``cand`` is full (the caller grows that buffer
    and calls again). active: ALL_ROWS, or a flag per target: groups without a flagged target
    get empty lists (block time steps)."""
    groups = groups_of_range(leaf, start, end, nxt, lo, hi, GROUP_SIZE)
    m = _lists_of_groups(groups, ZERO, groups.size, pos, h, lo, hi, 0.5 * support, start, end,
                         nxt, leaf, box_lo, box_hi, hmax, period, off, idx, ZERO, idx.size, cand,
                         active, spread)
    if m >= 0:
        off[hi - lo] = m
    return m


@njit(cache=True, parallel=True)
def group_neighbour_lists_threaded(chunks, pos, h, lo, hi, support, start, end, nxt, leaf, box_lo,
                                   box_hi, hmax, period, off, idx, cand, active, spread=0.0):
    """:func:`group_neighbour_lists` with the groups cut into ``chunks`` runs that
    numba threads serve at once, each into its own share of ``idx`` (in proportion
    to its particles); the shares are then closed up in order, so the lists are
    those of the serial call. Same returns (-1 also when one share is full)."""
    groups = groups_of_range(leaf, start, end, nxt, lo, hi, GROUP_SIZE)
    ng = groups.size
    n = max(hi - lo, 1)
    first = np.empty(chunks + 1, np.int64)  # first target particle of each chunk
    for c in range(chunks):
        g0 = c * ng // chunks
        first[c] = max(start[groups[g0]], lo) - lo if g0 < ng else hi - lo
    first[chunks] = hi - lo
    share = np.empty(chunks + 1, np.int64)
    for c in range(chunks + 1):
        share[c] = idx.size * first[c] // n
    stop = np.empty(chunks, np.int64)
    for c in prange(chunks):
        stop[c] = _lists_of_groups(groups, c * ng // chunks, (c + 1) * ng // chunks, pos, h, lo,
                                   hi, 0.5 * support, start, end, nxt, leaf, box_lo, box_hi, hmax,
                                   period, off, idx, share[c], share[c + 1], np.empty_like(cand),
                                   active, spread)
    return close_up(chunks, first, share, stop, off, idx, hi - lo)


@njit(cache=True)
def close_up(chunks, first, share, stop, off, idx, n):
    """Join the per-chunk shares idx[share[c]:stop[c]] of the lists of rows
    first[c]..first[c + 1]-1 into one CSR (off[:n + 1], idx): shares only move
    towards the front. Returns the entry count, or the first negative stop."""
    for c in range(chunks):
        if stop[c] < 0:
            return stop[c]
    m = 0
    for c in range(chunks):
        shift = share[c] - m
        for k in range(share[c], stop[c]):
            idx[k - shift] = idx[k]
        for i in range(first[c], first[c + 1]):
            off[i] -= shift
        m += stop[c] - share[c]
    off[n] = m
    return m


@njit(cache=True)
def _lists_of_groups(groups, g0, g1, pos, h, lo, hi, half, start, end, nxt, leaf, box_lo, box_hi,
                     hmax, period, off, idx, m, cap, cand, active, spread):
    """The lists of the targets in groups g0..g1-1, appended to idx[m:cap] (off[i - lo]:
    where i's list starts). Returns the new end, -1 if idx[:cap] is full, -2 if ``cand`` is."""
    cpos = np.empty((3, cand.size))
    glo = np.empty(3)
    ghi = np.empty(3)
    ch = np.empty(cand.size)
    d2 = np.empty(cand.size)
    flag = np.empty(cand.size, np.int64)
    for g in range(g0, g1):
        gnode = groups[g]
        a = max(start[gnode], lo)
        b = min(end[gnode], hi)
        if not any_active(active, a - lo, b - lo):
            for i in range(a, b):
                off[i - lo] = m
            continue
        hg = group_box(pos, h, ZERO, active, a, b, lo, glo, ghi)
        nc = gather_candidates(glo, ghi, 0.0, half, hg, hmax, start, end, nxt, leaf, box_lo,
                               box_hi, period, cand, spread, NO, 0.0)
        if nc < 0:
            return -2
        copy_coordinates(pos, cand, nc, cpos)
        for c in range(nc):
            ch[c] = h[cand[c]]
        for i in range(a, b):
            off[i - lo] = m
            if not row_on(active, i - lo):
                continue
            hi_ = h[i]
            candidate_distances2(pos, i, cpos, nc, period, d2)
            if m + nc > cap:
                return -1
            for c in range(nc):  # the tests first, in vector lanes
                rr = half * (hi_ + ch[c] + spread * abs(hi_ - ch[c]))
                flag[c] = d2[c] < rr * rr
            for c in range(nc):
                # branch-free compaction: a mispredicted branch per candidate costs more
                idx[m] = cand[c]
                m += flag[c]
    return m
