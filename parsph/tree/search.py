"""Tree walks for SPH: exact k-th-neighbour distances, radius counts and
symmetric neighbour lists.

Every walk visits particles in key order (see ``octree``), so the neighbour
lists, and every sum taken along them, come out in the canonical order.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from parsph.tree.octree import box_dist2, pair_dist2


@njit(cache=True, inline="always")
def _sift_down(heap, k):
    """Restore the max-heap property from the root after heap[0] was replaced."""
    p = 0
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
        p = s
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
def kth_neighbour_distance(pos, targets, k, start, end, nxt, leaf, box_lo, box_hi, period, out):
    """out[t] = distance from particle targets[t] to its k-th nearest *other* particle.

    Exact: a bounded max-heap of the k smallest squared distances, seeded with
    the k particles nearest in key order (a good first bound), then a tree walk
    that skips nodes farther than the current k-th distance. Ties do not change
    the k-th distance. With fewer than k other particles the farthest one is used.
    """
    n = pos.shape[0]
    kk = min(k, n - 1)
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
                heap[m] = pair_dist2(pos, i, pos[j], period)
                m += 1
        _heapify(heap, kk)
        xi = pos[i]
        node = 0
        while node < nn:
            if box_dist2(xi, box_lo[node], box_hi[node], period) >= heap[0]:
                node = nxt[node]
            elif leaf[node]:
                for j in range(start[node], end[node]):
                    if j >= wlo and j < whi:
                        continue
                    d2 = pair_dist2(pos, i, pos[j], period)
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
        xi = pos[i]
        c = 0
        node = 0
        while node < nn:
            if box_dist2(xi, box_lo[node], box_hi[node], period) >= r2:
                node = nxt[node]
            elif leaf[node]:
                for j in range(start[node], end[node]):
                    if j != i and pair_dist2(pos, i, pos[j], period) < r2:
                        c += 1
                node = nxt[node]
            else:
                node += 1
        out[t] = c


@njit(cache=True)
def neighbour_lists(pos, h, targets, support, start, end, nxt, leaf, box_lo, box_hi, hmax, period,
                    capacity):
    """CSR lists of every j (self included) with r_ij < support * (h_i + h_j) / 2.

    Returns (offsets, indices); offsets has targets.size + 1 entries. The pair
    criterion uses the mean smoothing length h_ij, so the lists are
    reciprocal: j is in i's list exactly when i is in j's.
    """
    off = np.empty(targets.size + 1, np.int64)
    idx = np.empty(max(capacity, 16), np.int64)
    nn = start.size
    half = 0.5 * support
    m = 0
    for t in range(targets.size):
        off[t] = m
        i = targets[t]
        xi = pos[i]
        hi_ = h[i]
        node = 0
        while node < nn:
            reach = half * (hi_ + hmax[node])
            if box_dist2(xi, box_lo[node], box_hi[node], period) >= reach * reach:
                node = nxt[node]
            elif leaf[node]:
                for j in range(start[node], end[node]):
                    rr = half * (hi_ + h[j])
                    if pair_dist2(pos, i, pos[j], period) < rr * rr:
                        if m == idx.size:
                            grown = np.empty(2 * idx.size, np.int64)
                            grown[:m] = idx[:m]
                            idx = grown
                        idx[m] = j
                        m += 1
                node = nxt[node]
            else:
                node += 1
    off[targets.size] = m
    return off, idx[:m]
