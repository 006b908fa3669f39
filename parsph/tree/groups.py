"""Walk groups: the tree nodes whose particles share one walk (of the neighbour
searches and of gravity alike), what a group's walk shares (one gather of
candidates, their coordinates and distances), and reductions over the lists.

A group is a highest node with at most ``GROUP_SIZE`` particles (or a leaf);
the domain decomposition never cuts one, so the groups do not depend on the
number of ranks.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from parsph.tree.octree import min_image, span_box_dist2

#: particles per walk group, of the neighbour walks and of the gravity walks alike
GROUP_SIZE = np.int64(64)  # int64: a literal global would type as Literal[int](64)
#: the row flags that mean "every row" (no block-step subset): an empty array, so that
#: the searches take one array type and compile once for both cases (do not write to it)
ALL_ROWS = np.zeros(0, np.uint8)
#: the gathers reach this much further than their tests: a box gap is rounded otherwise
#: than a pair's minimum-image distance, and a pair at the exact edge of the test must
#: not be missed from one side only (the lists are symmetric: parsph.physics.pair_mirror)
GATHER_MARGIN = 1.0 + 1e-9
#: the first index of a whole-range call: numba types it int64, where a literal 0 would
#: be Literal[int](0) and compile the range kernel a second time for the threaded callers
ZERO = np.int64(0)
#: the same for a flag (a literal True or False is a type of its own)
YES, NO = np.bool_(True), np.bool_(False)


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


# gather_candidates, group_box, copy_coordinates and run_candidates run once per group
# or run of rows: they are called, not inlined (numba's inline="always" copied each
# into every search kernel: the kept-pair search compiled in 8.4 s instead of 3.4 s,
# and ran no faster).
@njit(cache=True)
def gather_candidates(glo, ghi, rfix, coef, hg, hmax, start, end, nxt, leaf, box_lo, box_hi,
                      period, cand, spread, either, skin):
    """Indices of the particles of every leaf whose box comes within
    rfix + coef (hg + hmax[node] + spread |hg - hmax[node]|) of the box glo..ghi (a
    group's node box, or the box of its active particles; spread 1:
    2 coef max(hg, hmax[node])), in key order; ``either``: within the larger of rfix
    and the second term instead of their sum; plus skin (hg + hmax[node]) (the skin of
    :mod:`parsph.tree.skin_lists`, 0 elsewhere). Returns the count, or -1 if ``cand``
    is too small."""
    nn = start.size
    m = 0
    node = 0
    while node < nn:
        pair = coef * (hg + hmax[node] + spread * abs(hg - hmax[node]))
        reach = (max(rfix, pair) if either else rfix + pair) + skin * (hg + hmax[node])
        reach *= GATHER_MARGIN
        if span_box_dist2(glo, ghi, box_lo, box_hi, node, period) >= reach * reach:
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


@njit(cache=True)
def group_box(pos, weight, wlo, active, a, b, lo, glo, ghi) -> float:
    """The box glo..ghi of rows a..b-1 flagged in ``active[i - lo]`` (all: ALL_ROWS),
    and the largest ``weight[i - wlo]`` among them. With block time steps a group is
    often only partly active: its active particles' box gathers fewer candidates than
    the node's box, and the same ones within reach of them (the same lists and bits).
    The gravity walk forms the same box in line, beside its per-group minima."""
    wmax = 0.0
    for k in range(3):
        glo[k] = np.inf
        ghi[k] = -np.inf
    for i in range(a, b):
        if row_on(active, i - lo):
            wmax = max(wmax, weight[i - wlo])
            for k in range(3):
                glo[k] = min(glo[k], pos[i, k])
                ghi[k] = max(ghi[k], pos[i, k])
    return wmax


@njit(cache=True)
def copy_coordinates(pos, cand, nc, cpos):
    """cpos[k, c] = pos[cand[c], k]: the group's candidates as contiguous rows, so that
    the distance loop below runs on unit-stride arrays."""
    for c in range(nc):
        j = cand[c]
        cpos[0, c] = pos[j, 0]
        cpos[1, c] = pos[j, 1]
        cpos[2, c] = pos[j, 2]


#: a group whose gather holds more than LOOSE * k candidates (a group spread over
#: very different h, as in a centrally concentrated set) hands each run of RUN rows
#: only the candidates near that run's own box
LOOSE = 10
RUN = 8


@njit(cache=True)
def run_candidates(cpos, cand, ch, nc, rlo, rhi, rfix, coef, hr, spread, skin, period, flag,
                   rcand, rcpos, rch) -> int:
    """The candidates c of a group's gather (coordinates cpos, h ch) that come within
    max(rfix, coef (hr + ch[c] + spread |hr - ch[c]|)) + skin (hr + ch[c]) of the box
    rlo..rhi (a run of its rows; hr their largest h), into rcand/rcpos/rch in key
    order; returns their count. The test has a margin far above rounding, so that it
    never drops a candidate the pair test of a row inside the box would keep."""
    tiny = 1e-15 * (period[0] + period[1] + period[2])
    for c in range(nc):  # the tests first, in vector lanes
        d2 = 0.0
        for k in range(3):
            x = cpos[k, c]
            g = max(rlo[k] - x, x - rhi[k], 0.0)
            if period[k] > 0.0:
                g = min(g, max(rlo[k] - x - period[k], x - period[k] - rhi[k], 0.0),
                        max(rlo[k] - x + period[k], x + period[k] - rhi[k], 0.0))
            d2 += g * g
        reach = max(rfix, coef * (hr + ch[c] + spread * abs(hr - ch[c]))) + skin * (hr + ch[c])
        reach = reach * (1.0 + 1e-9) + tiny
        flag[c] = d2 < reach * reach
    m = 0
    for c in range(nc):
        rcand[m] = cand[c]
        rcpos[0, m], rcpos[1, m], rcpos[2, m] = cpos[0, c], cpos[1, c], cpos[2, c]
        rch[m] = ch[c]
        m += flag[c]
    return m


@njit(cache=True, inline="always")
def candidate_distances2(pos, i, cpos, nc, period, d2):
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
def row_on(active, k) -> bool:
    """Whether row k is flagged (every row is when ``active`` is ALL_ROWS)."""
    return active.size == 0 or active[k] != 0


@njit(cache=True, inline="always")
def any_active(active, a, b) -> bool:
    """Whether any row of a..b-1 is flagged (see :func:`row_on`)."""
    if active.size == 0:
        return True
    for i in range(a, b):
        if active[i]:
            return True
    return False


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
def scatter_minimum(off, idx, values, out):
    """The reverse of :func:`list_minimum`, in place: out[j] = min(out[j], values[t])
    for every target t whose list off[t]:off[t + 1] holds row j."""
    for t in range(off.size - 1):
        v = values[t]
        for n in range(off[t], off[t + 1]):
            if v < out[idx[n]]:
                out[idx[n]] = v
