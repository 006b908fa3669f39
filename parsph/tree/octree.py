"""Linear octree over key-sorted particles, stored in depth-first pre-order.

Node ``i`` covers the sorted particle range ``start[i]:end[i]``. Its first
child, if it has any, is node ``i + 1``; ``next[i]`` is the node that follows
its whole subtree. A walk is then a single loop::

    node = 0
    while node < n_nodes:
        if can_skip(node):  node = next[node]
        elif leaf[node]:    visit particles; node = next[node]
        else:               node += 1

and it visits particles in key order whatever the leaf size. Nodes split at
the first Morton digit where their particles differ, so there are no chains
of single-child nodes and at most 2n - 1 nodes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass
class Tree:
    """Struct of arrays for one octree (see module docstring)."""

    start: np.ndarray  # int64 (n_nodes,)
    end: np.ndarray  # int64
    next: np.ndarray  # int64
    leaf: np.ndarray  # bool
    depth: np.ndarray  # int64: cell depth; the node's Morton cell has size box_size / 2**depth
    box_lo: np.ndarray  # (n_nodes, 3) tight bounding box of the node's particles
    box_hi: np.ndarray
    hmax: np.ndarray  # (n_nodes,) max smoothing length in the node

    @property
    def n_nodes(self) -> int:
        return self.start.size

    def refit(self, pos: np.ndarray) -> None:
        """Tight boxes for the current positions (the topology stays)."""
        self.box_lo, self.box_hi = node_boxes(self.start, self.end, self.next, self.leaf, pos)

    def set_hmax(self, h: np.ndarray) -> None:
        node_hmax(self.start, self.end, self.next, self.leaf, h, self.hmax)


def build_tree(keys: np.ndarray, pos: np.ndarray, leaf_size: int = 8) -> Tree:
    """Build the octree of key-sorted particles ``keys`` at positions ``pos``."""
    start, end, nxt, leaf, depth = _build_topology(keys, leaf_size)
    box_lo, box_hi = node_boxes(start, end, nxt, leaf, pos)
    return Tree(start, end, nxt, leaf, depth, box_lo, box_hi, np.zeros(start.size))


def build_forest(keys: np.ndarray, pos: np.ndarray, firsts: np.ndarray, ends: np.ndarray,
                 leaf_size: int = 8) -> tuple[Tree, np.ndarray]:
    """One subtree per key-sorted particle range firsts[i]:ends[i] (consecutive,
    covering all particles), laid out one after another: a forest that walks
    like one tree. Each subtree is exactly the serial tree's subtree of that
    range, since a node's split depends only on the keys inside it. Returns
    the forest and the node index of every root."""
    parts, roots, off = [], [], 0
    for a, b in zip(firsts, ends):
        s, e, nxt, leaf, depth = _build_topology(keys[a:b], leaf_size)
        parts.append((s + a, e + a, nxt + off, leaf, depth))
        roots.append(off)
        off += s.size
    if parts:
        start, end, nxt, leaf, depth = (np.concatenate(x) for x in zip(*parts))
    else:
        start = end = nxt = depth = np.empty(0, np.int64)
        leaf = np.empty(0, np.bool_)
    box_lo, box_hi = node_boxes(start, end, nxt, leaf, pos)
    return (Tree(start, end, nxt, leaf, depth, box_lo, box_hi, np.zeros(start.size)),
            np.array(roots, np.int64))


@njit(cache=True)
def _top_differing_group(a: np.uint64, b: np.uint64) -> int:
    """Index (0..20) of the most significant 3-bit digit where a and b differ, or -1."""
    x = a ^ b
    g = -1
    while x != np.uint64(0):
        x = x >> np.uint64(3)
        g += 1
    return g


@njit(cache=True)
def _build_topology(keys, leaf_size):
    n = keys.size
    cap = max(2 * n, 1)
    start = np.empty(cap, np.int64)
    end = np.empty(cap, np.int64)
    leaf = np.empty(cap, np.bool_)
    depth = np.empty(cap, np.int64)
    stack_s = np.empty(8 * 64, np.int64)
    stack_e = np.empty(8 * 64, np.int64)
    top = 0
    nn = 0
    if n > 0:
        stack_s[0] = 0
        stack_e[0] = n
        top = 1
    while top > 0:
        top -= 1
        s = stack_s[top]
        e = stack_e[top]
        node = nn
        nn += 1
        start[node] = s
        end[node] = e
        g = _top_differing_group(keys[s], keys[e - 1])
        depth[node] = 20 - g
        if e - s <= leaf_size or g < 0:
            leaf[node] = True
            continue
        leaf[node] = False
        shift = np.uint64(3 * g)
        # children = runs of equal digit g; push in reverse so the first is popped first
        cut_e = e
        p = e - 1
        dcur = (keys[p] >> shift) & np.uint64(7)
        while p >= s:
            d = (keys[p] >> shift) & np.uint64(7)
            if d != dcur:
                stack_s[top] = p + 1
                stack_e[top] = cut_e
                top += 1
                cut_e = p + 1
                dcur = d
            p -= 1
        stack_s[top] = s
        stack_e[top] = cut_e
        top += 1
    start = start[:nn].copy()
    end = end[:nn].copy()
    leaf = leaf[:nn].copy()
    depth = depth[:nn].copy()
    # subtree sizes from the back: children of i are i+1, i+1+size[i+1], ...
    size = np.ones(nn, np.int64)
    for i in range(nn - 1, -1, -1):
        if not leaf[i]:
            c = i + 1
            tot = 1
            while c < nn and start[c] < end[i]:
                tot += size[c]
                c += size[c]
            size[i] = tot
    nxt = np.arange(nn) + size
    return start, end, nxt, leaf, depth


def node_boxes(start, end, nxt, leaf, pos):
    """Tight bounding boxes of every node's particles."""
    return node_hboxes(start, end, nxt, leaf, pos, np.zeros(pos.shape[0]))


@njit(cache=True)
def node_hmax(start, end, nxt, leaf, h, out):
    """Largest smoothing length below each node, bottom-up."""
    nn = start.size
    for i in range(nn - 1, -1, -1):
        m = 0.0
        if leaf[i]:
            for j in range(start[i], end[i]):
                m = max(m, h[j])
        else:
            c = i + 1
            while c < nxt[i]:
                m = max(m, out[c])
                c = nxt[c]
        out[i] = m


@njit(cache=True)
def node_hboxes(start, end, nxt, leaf, pos, h):
    """Bounding boxes of the particles' spheres of radius h, bottom-up: a point
    farther than h_i from a node's h-box is outside every kernel overlap
    r < h_i + h_j with the node's particles (tighter than box + max h when one
    particle has a large h)."""
    nn = start.size
    lo = np.empty((nn, 3))
    hi = np.empty((nn, 3))
    for i in range(nn - 1, -1, -1):
        for k in range(3):
            lo[i, k] = np.inf
            hi[i, k] = -np.inf
        if leaf[i]:
            for j in range(start[i], end[i]):
                for k in range(3):
                    lo[i, k] = min(lo[i, k], pos[j, k] - h[j])
                    hi[i, k] = max(hi[i, k], pos[j, k] + h[j])
        else:
            c = i + 1
            while c < nxt[i]:
                for k in range(3):
                    lo[i, k] = min(lo[i, k], lo[c, k])
                    hi[i, k] = max(hi[i, k], hi[c, k])
                c = nxt[c]
    return lo, hi


@njit(cache=True, inline="always")
def boxes_dist2(alo, ahi, a, blo, bhi, b) -> float:
    """Squared distance between box a of (alo, ahi) and box b of (blo, bhi), open axes."""
    d2 = 0.0
    for k in range(3):
        g = max(0.0, blo[b, k] - ahi[a, k], alo[a, k] - bhi[b, k])
        d2 += g * g
    return d2


@njit(cache=True, inline="always")
def min_image(dx: float, period: float) -> float:
    """Shortest periodic separation along one axis (period 0: open axis)."""
    if period > 0.0:
        if dx > 0.5 * period:
            dx -= period
        elif dx < -0.5 * period:
            dx += period
    return dx


@njit(cache=True, inline="always")
def _interval_gap(x: float, lo: float, hi: float) -> float:
    if x < lo:
        return lo - x
    if x > hi:
        return x - hi
    return 0.0


@njit(cache=True, inline="always")
def box_dist2(x0, x1, x2, box_lo, box_hi, node, period) -> float:
    """Squared distance from the point (x0, x1, x2) to the box of ``node``,
    periodic where period > 0 (scalar arguments: no array views in hot walks)."""
    d2 = 0.0
    for k in range(3):
        x = x0 if k == 0 else (x1 if k == 1 else x2)
        lo = box_lo[node, k]
        hi = box_hi[node, k]
        g = _interval_gap(x, lo, hi)
        if g > 0.0 and period[k] > 0.0:
            g = min(g, _interval_gap(x + period[k], lo, hi), _interval_gap(x - period[k], lo, hi))
        d2 += g * g
    return d2


@njit(cache=True, inline="always")
def pair_offset(pos, i, j, period) -> tuple[float, float, float]:
    """x_i - x_j, minimum image on periodic axes: the one formula every pair
    loop uses, so that a pair's separation has the same bits everywhere."""
    return (min_image(pos[i, 0] - pos[j, 0], period[0]),
            min_image(pos[i, 1] - pos[j, 1], period[1]),
            min_image(pos[i, 2] - pos[j, 2], period[2]))


@njit(cache=True, inline="always")
def pair_dist2(pos, i, j, period) -> float:
    """Squared minimum-image distance between particles i and j."""
    dx, dy, dz = pair_offset(pos, i, j, period)
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always")
def _gap_periodic(alo, ahi, blo, bhi, period) -> float:
    g = max(0.0, blo - ahi, alo - bhi)
    if g > 0.0 and period > 0.0:
        g = min(g, max(0.0, blo + period - ahi, alo - bhi - period),
                max(0.0, blo - period - ahi, alo - bhi + period))
    return g


@njit(cache=True, inline="always")
def span_box_dist2(glo, ghi, box_lo, box_hi, b, period) -> float:
    """Squared distance between the box glo..ghi and the box of node b."""
    d2 = 0.0
    for k in range(3):
        g = _gap_periodic(glo[k], ghi[k], box_lo[b, k], box_hi[b, k], period[k])
        d2 += g * g
    return d2
