"""Ghost particles for the SPH stages.

A rank describes where it needs remote particles by the boxes of its own
tree groups (at most ``HALO_GROUP`` particles each) with a reach per box; the
descriptors are allgathered, and every rank sends each other rank the own
particles that come within reach of one of its boxes (Alltoallv).

Two kinds of reach:

* radius:  a fixed r per box (the k-th-neighbour search: every particle
  within r of an own particle),
* kernel:  half the support times (h_box + h_j), the pair-mean condition
  r_ij < support h_ij of the neighbour lists: every particle that can
  interact with an own particle, whichever of the two smoothing lengths is
  larger.

Ghost rows come in rank order and, from each sender, in key order. Since the
ranks' key ranges are ordered, the ghosts from lower ranks precede the own
particles in the canonical order and the others follow them: a rank's work
array [lower ghosts, own, upper ghosts] is sorted without sorting.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from parsph.tree.octree import _gap_periodic, box_dist2, node_hmax
from parsph.tree.groups import groups_of_range

#: particles per receiving box
HALO_GROUP = 256


@njit(cache=True)
def _box_gap2(alo, ahi, a, blo, bhi, b, period) -> float:
    d2 = 0.0
    for k in range(3):
        g = _gap_periodic(alo[a, k], ahi[a, k], blo[b, k], bhi[b, k], period[k])
        d2 += g * g
    return d2


@njit(cache=True)
def mark_within(pos, h, coef, glo, ghi, reach, start, end, nxt, leaf, box_lo, box_hi, hmax,
                period, mark):
    """mark[j] = True for every particle j of the tree with a distance to some
    box g below reach[g] + coef h[j]."""
    nn = start.size
    for g in range(glo.shape[0]):
        node = 0
        while node < nn:
            r = reach[g] + coef * hmax[node]
            if _box_gap2(glo, ghi, g, box_lo, box_hi, node, period) >= r * r:
                node = nxt[node]
            elif leaf[node]:
                for j in range(start[node], end[node]):
                    rr = reach[g] + coef * h[j]
                    if box_dist2(pos[j, 0], pos[j, 1], pos[j, 2], glo, ghi, g, period) < rr * rr:
                        mark[j] = True
                node = nxt[node]
            else:
                node += 1


@njit(cache=True)
def _group_max(groups, start, end, values):
    out = np.empty(groups.size)
    for g in range(groups.size):
        m = 0.0
        for i in range(start[groups[g]], end[groups[g]]):
            m = max(m, values[i])
        out[g] = m
    return out


class Halo:
    """The ghost lists of one exchange, kept so that a refresh can resend the same rows."""

    def __init__(self, domain) -> None:
        self.domain = domain
        self.lists: list[np.ndarray] = []
        self.send_counts = np.zeros(domain.size, np.int64)
        self.recv_counts = np.zeros(domain.size, np.int64)
        self.n_lower = 0
        self.n_ghosts = 0

    def select(self, tree, pos, h, period, radius: np.ndarray | None, support: float) -> None:
        """Choose the rows to send (collective). radius: per own particle (radius
        reach), or None for the kernel reach with smoothing lengths ``h``."""
        dom = self.domain
        n = pos.shape[0]
        groups = groups_of_range(tree.leaf, tree.start, tree.end, tree.next, 0, n, HALO_GROUP)
        if radius is not None:
            reach, coef = _group_max(groups, tree.start, tree.end, radius), 0.0
            hh = np.zeros(n)
        else:
            coef = 0.5 * support
            reach, hh = coef * _group_max(groups, tree.start, tree.end, h), h
        desc = np.empty((groups.size, 7))
        desc[:, 0:3] = tree.box_lo[groups]
        desc[:, 3:6] = tree.box_hi[groups]
        desc[:, 6] = reach
        counts = np.array(dom.allgather(groups.size), np.int64)
        every = dom.allgatherv(desc)
        edges = np.concatenate(([0], np.cumsum(counts)))
        hmax = np.empty(tree.n_nodes)
        node_hmax(tree.start, tree.end, tree.next, tree.leaf, hh, hmax)
        self.lists = []
        for r in range(dom.size):
            if r == dom.rank or n == 0:
                self.lists.append(np.empty(0, np.int64))
                continue
            d = every[edges[r]:edges[r + 1]]
            mark = np.zeros(n, np.bool_)
            mark_within(pos, hh, coef, np.ascontiguousarray(d[:, 0:3]),
                        np.ascontiguousarray(d[:, 3:6]), np.ascontiguousarray(d[:, 6]),
                        tree.start, tree.end, tree.next, tree.leaf, tree.box_lo, tree.box_hi,
                        hmax, period, mark)
            self.lists.append(np.flatnonzero(mark))
        self.send_counts = np.array([ls.size for ls in self.lists], np.int64)
        self.recv_counts = dom.alltoall_counts(self.send_counts)
        self.n_lower = int(self.recv_counts[:dom.rank].sum())
        self.n_ghosts = int(self.recv_counts.sum())

    def send(self, fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The ghost rows of each own-row array in ``fields`` (collective)."""
        order = np.concatenate(self.lists) if self.lists else np.empty(0, np.int64)
        out = {}
        for name, arr in fields.items():
            view = arr.view(np.int64) if arr.dtype == np.uint64 else arr
            got = self.domain.alltoallv(view[order], self.send_counts, self.recv_counts)
            out[name] = got.view(arr.dtype)
        return out

    def reduce_min(self, ghost_values: np.ndarray, own_values: np.ndarray) -> None:
        """The reverse of :meth:`send` (collective): each rank returns the values it
        holds for its ghost rows (in ghost order) to their owners, which keep the
        smallest: own_values[r] = min(own_values[r], every ghost copy's value)."""
        got = self.domain.alltoallv(ghost_values, self.recv_counts, self.send_counts)
        order = np.concatenate(self.lists) if self.lists else np.empty(0, np.int64)
        np.minimum.at(own_values, order, got)
