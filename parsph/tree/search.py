"""Tree walks for SPH: exact k-th-neighbour distances, radius counts and
symmetric neighbour lists.

Every walk visits particles in key order (see ``octree``), so the neighbour
lists, and every sum taken along them, come out in the canonical order.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from parsph.tree.octree import box_box_dist2, box_dist2, min_image, pair_dist2


@njit(cache=True, inline="always")
def _sift_down(heap, k, p=0):
    """Restore the max-heap property below position p (the root by default)."""
    while True:
        c = 2 * p + 1
        if c >= k:
            break
        if c + 1 < k and heap[c + 1] > heap[c]:
            c += 1
        if heap[c] > heap[p]:
            heap[c], heap[p] = heap[p], heap[c]
            p = c
        else:
            break


@njit(cache=True)
def _heapify(heap, k):
    for s in range(k // 2 - 1, -1, -1):
        _sift_down(heap, k, s)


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
            r2 = r * r
            m = 0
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
                r *= 1.3 if m > 0 else 2.0
            else:
                break
            retries += 1
        out[t] = np.sqrt(select_kth(buf, m, kk - 1))
    return retries


# ---- group walks: one tree walk per leaf, shared by the leaf's particles ----

#: particles per walk group, of the neighbour walks and of the gravity walks alike
GROUP_SIZE = 64


@njit(cache=True)
def groups_of_range(leaf, start, end, nxt, lo, hi, group_size):
    """The highest nodes with at most ``group_size`` particles (or leaves) that
    overlap the particle range [lo, hi), in key order: the groups that share
    one candidate gather."""
    out = np.empty(leaf.size, np.int64)
    m = 0
    node = 0
    while node < leaf.size:
        if end[node] <= lo or start[node] >= hi:
            node = nxt[node]
        elif leaf[node] or end[node] - start[node] <= group_size:
            out[m] = node
            m += 1
            node = nxt[node]
        else:
            node += 1
    return out[:m]


def walk_groups(leaf, start, end, nxt, lo, hi, group_size) -> np.ndarray:
    """Particle ranges (rows first, last) that share one gravity walk: the highest
    nodes with at most ``group_size`` particles (or leaves), in key order. The
    domain decomposition never cuts such a node, so the groups, and the sums
    of every particle, do not depend on the number of ranks."""
    g = groups_of_range(leaf, start, end, nxt, lo, hi, group_size)
    return np.column_stack([np.maximum(start[g], lo), np.minimum(end[g], hi)])


@njit(cache=True)
def select_kth(buf, m, k):
    """The k-th smallest (0-based) of buf[:m], by in-place quickselect (buf is scratch)."""
    lo = 0
    hi = m - 1
    while hi > lo:
        mid = (lo + hi) // 2
        # median of three as pivot
        a, b, c = buf[lo], buf[mid], buf[hi]
        pivot = max(min(a, b), min(max(a, b), c))
        i = lo
        j = hi
        while i <= j:
            while buf[i] < pivot:
                i += 1
            while buf[j] > pivot:
                j -= 1
            if i <= j:
                buf[i], buf[j] = buf[j], buf[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            return buf[k]
    return buf[k]


@njit(cache=True, inline="always")
def _gather(group, rfix, coef, hg, hmax, start, end, nxt, leaf, box_lo, box_hi, period, cand):
    """Indices of the particles of every leaf whose box comes within
    rfix + coef (hg + hmax[node]) of the group's box, in key order.
    Returns the count, or -1 if ``cand`` is too small."""
    nn = start.size
    m = 0
    node = 0
    while node < nn:
        reach = rfix + coef * (hg + hmax[node])
        if box_box_dist2(box_lo, box_hi, group, node, period) >= reach * reach:
            node = nxt[node]
        elif leaf[node]:
            for j in range(start[node], end[node]):
                if m == cand.size:
                    return -1
                cand[m] = j
                m += 1
            node = nxt[node]
        else:
            node += 1
    return m


@njit(cache=True, inline="always")
def _copy_coordinates(pos, cand, nc, cpos):
    """cpos[k, c] = pos[cand[c], k]: the group's candidates as contiguous rows, so that
    the distance loop below runs on unit-stride arrays."""
    for c in range(nc):
        j = cand[c]
        cpos[0, c] = pos[j, 0]
        cpos[1, c] = pos[j, 1]
        cpos[2, c] = pos[j, 2]


@njit(cache=True, inline="always")
def _distances2(pos, i, cpos, nc, period, d2):
    """d2[c] = squared minimum-image distance from particle i to candidate c, with the
    same operations as ``pair_dist2`` (so the same bits), branch-free enough for SIMD."""
    x0, x1, x2 = pos[i, 0], pos[i, 1], pos[i, 2]
    p0, p1, p2 = period[0], period[1], period[2]
    for c in range(nc):
        dx = min_image(x0 - cpos[0, c], p0)
        dy = min_image(x1 - cpos[1, c], p1)
        dz = min_image(x2 - cpos[2, c], p2)
        d2[c] = dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always")
def _any_active(active, a, b):
    for i in range(a, b):
        if active[i]:
            return True
    return False


@njit(cache=True)
def compact_lists(off, idx, rows):
    """The CSR lists of ``rows`` alone (rows index ``off``), in that order."""
    out_off = np.empty(rows.size + 1, np.int64)
    m = 0
    for t in range(rows.size):
        out_off[t] = m
        m += off[rows[t] + 1] - off[rows[t]]
    out_off[rows.size] = m
    out_idx = np.empty(m, np.int64)
    for t in range(rows.size):
        a = off[rows[t]]
        n = off[rows[t] + 1] - a
        out_idx[out_off[t]:out_off[t] + n] = idx[a:a + n]
    return out_off, out_idx


@njit(cache=True)
def list_minimum(off, idx, values):
    """out[t] = the smallest values[j] over the list off[t]:off[t + 1] of target t."""
    out = np.empty(off.size - 1, values.dtype)
    for t in range(off.size - 1):
        m = 4611686018427387904  # 2^62 for an empty list (lists hold the target itself)
        for n in range(off[t], off[t + 1]):
            m = min(m, values[idx[n]])
        out[t] = m
    return out


@njit(cache=True)
def group_neighbour_lists(pos, h, lo, hi, support, start, end, nxt, leaf, box_lo, box_hi, hmax,
                          period, off, idx, cand, active):
    """CSR lists of every j (self included) with r_ij < support * (h_i + h_j) / 2,
    for the contiguous targets lo..hi-1 (h_ij pair mean: the lists are reciprocal), with one
    candidate gather per tree group. Returns the entry count, -1 if ``idx`` is full, -2 if
    ``cand`` is full (the caller grows that buffer and calls again). active: None, or a
    flag per target: groups without a flagged target get empty lists (block time steps)."""
    groups = groups_of_range(leaf, start, end, nxt, lo, hi, GROUP_SIZE)
    m = _lists_of_groups(groups, 0, groups.size, pos, h, lo, hi, 0.5 * support, start, end, nxt,
                         leaf, box_lo, box_hi, hmax, period, off, idx, 0, idx.size, cand, active)
    if m >= 0:
        off[hi - lo] = m
    return m


@njit(cache=True, parallel=True)
def group_neighbour_lists_threaded(chunks, pos, h, lo, hi, support, start, end, nxt, leaf, box_lo,
                                   box_hi, hmax, period, off, idx, cand, active):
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
                                   active)
    for c in range(chunks):
        if stop[c] < 0:
            return stop[c]
    m = 0
    for c in range(chunks):  # close up: shares only move towards the front
        shift = share[c] - m
        for k in range(share[c], stop[c]):
            idx[k - shift] = idx[k]
        for i in range(first[c], first[c + 1]):
            off[i] -= shift
        m += stop[c] - share[c]
    off[hi - lo] = m
    return m


@njit(cache=True)
def _lists_of_groups(groups, g0, g1, pos, h, lo, hi, half, start, end, nxt, leaf, box_lo, box_hi,
                     hmax, period, off, idx, m, cap, cand, active):
    """The lists of the targets in groups g0..g1-1, appended to idx[m:cap] (off[i - lo]:
    where i's list starts). Returns the new end, -1 if idx[:cap] is full, -2 if ``cand`` is."""
    cpos = np.empty((3, cand.size))
    ch = np.empty(cand.size)
    d2 = np.empty(cand.size)
    for g in range(g0, g1):
        gnode = groups[g]
        a = max(start[gnode], lo)
        b = min(end[gnode], hi)
        if active is not None and not _any_active(active, a - lo, b - lo):
            for i in range(a, b):
                off[i - lo] = m
            continue
        nc = _gather(gnode, 0.0, half, hmax[gnode], hmax, start, end, nxt, leaf, box_lo, box_hi,
                     period, cand)
        if nc < 0:
            return -2
        _copy_coordinates(pos, cand, nc, cpos)
        for c in range(nc):
            ch[c] = h[cand[c]]
        for i in range(a, b):
            off[i - lo] = m
            if active is not None and not active[i - lo]:
                continue
            hi_ = h[i]
            _distances2(pos, i, cpos, nc, period, d2)
            if m + nc > cap:
                return -1
            for c in range(nc):
                # branch-free compaction: a mispredicted branch per candidate costs more
                rr = half * (hi_ + ch[c])
                idx[m] = cand[c]
                m += 1 if d2[c] < rr * rr else 0
    return m


@njit(cache=True)
def group_kth_distance(pos, lo, hi, k, guess, start, end, nxt, leaf, box_lo, box_hi, period,
                       out, cand, active):
    """Exact k-th-neighbour distances of targets lo..hi-1 from radius guesses
    (last step's kernel supports): one gather per leaf with the largest guess;
    a particle with fewer than k candidates inside its own guess falls back to
    the single-particle search. Returns -2 if ``cand`` is too small (k clamped
    by the caller as in :func:`kth_neighbour_distance`). active: None, or a flag per
    target: groups without a flagged target are skipped (out keeps its values)."""
    if k > pos.shape[0] - 1:
        out[:] = np.inf
        return 0
    groups = groups_of_range(leaf, start, end, nxt, lo, hi, GROUP_SIZE)
    return _kth_of_groups(groups, 0, groups.size, pos, lo, hi, k, guess, start, end, nxt, leaf,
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
    cpos = np.empty((3, cand.size))
    d2 = np.empty(cand.size)
    one = np.empty(1, np.int64)
    res = np.empty(1)
    for g in range(g0, g1):
        gnode = groups[g]
        a = max(start[gnode], lo)
        b = min(end[gnode], hi)
        if active is not None and not _any_active(active, a - lo, b - lo):
            continue
        if kk <= 0:
            for i in range(a, b):
                out[i - lo] = 0.0
            continue
        rg = 0.0
        for i in range(a, b):
            if active is None or active[i - lo]:
                rg = max(rg, guess[i - lo])
        nc = _gather(gnode, rg, 0.0, 0.0, box_lo[:, 0], start, end, nxt, leaf, box_lo, box_hi,
                     period, cand)
        if nc < 0:
            return -2
        _copy_coordinates(pos, cand, nc, cpos)
        for i in range(a, b):
            if active is not None and not active[i - lo]:
                continue
            r2 = guess[i - lo] * guess[i - lo]
            _distances2(pos, i, cpos, nc, period, d2)
            m = 0
            for c in range(nc):
                buf[m] = d2[c]
                m += 1 if (d2[c] < r2) & (cand[c] != i) else 0
            if m >= kk:
                out[i - lo] = np.sqrt(select_kth(buf, m, kk - 1))
            else:
                one[0] = i
                kth_neighbour_distance_guess(pos, one, kk, guess[i - lo:i - lo + 1], start, end,
                                             nxt, leaf, box_lo, box_hi, period, res)
                out[i - lo] = res[0]
    return 0
