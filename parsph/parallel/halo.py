"""Ghost particles for the SPH stages.

A rank describes where it needs remote particles by the boxes of its own
tree groups (at most ``HALO_GROUP`` particles each) with a reach per box, and
every rank sends each other rank the own particles that come within reach of
one of its boxes. Nothing of this is collective beyond a fixed summary: every
rank allgathers ``SUMMARY_BOXES`` boxes covering its groups, each with the
largest reach and the largest kernel reach of its particles (64 doubles per
rank). From the summaries every rank finds, the same way on both sides of each
pair, which ranks may need its particles and which may hold particles it needs;
the group boxes then go point to point only to the latter, and the ghost rows
come back point to point. The summary test only drops pairs that the exact
test (:func:`mark_within`) would find empty, so the ghosts are the same.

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
from parsph.tree.groups import ZERO, groups_of_range

#: particles per receiving box
HALO_GROUP = 256
#: boxes per rank in the allgathered summary (consecutive runs of groups)
SUMMARY_BOXES = 8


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
        node = ZERO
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


@njit(cache=True)
def _summary(groups, start, end, box_lo, box_hi, reach, kernel_h) -> np.ndarray:
    """SUMMARY_BOXES rows (lo 3, hi 3, reach, kernel reach) covering the groups in
    runs of consecutive groups (compact: groups come in Morton order; the runs are
    numpy's array_split of them); empty rows have lo = +inf, hi = -inf and reach -1."""
    out = np.empty((SUMMARY_BOXES, 8))
    out[:, 0:3], out[:, 3:6], out[:, 6:8] = np.inf, -np.inf, -1.0
    per, extra = divmod(groups.size, SUMMARY_BOXES)
    j = 0  # the next group
    for b in range(SUMMARY_BOXES):
        for _ in range(per + (1 if b < extra else 0)):
            g = groups[j]
            for k in range(3):
                out[b, k] = min(out[b, k], box_lo[g, k])
                out[b, 3 + k] = max(out[b, 3 + k], box_hi[g, k])
            out[b, 6] = max(out[b, 6], reach[j])
            out[b, 7] = max(out[b, 7], 0.0)
            for i in range(start[g], end[g]):
                out[b, 7] = max(out[b, 7], kernel_h[i])
            j += 1
    return out


def _periodic_gap2(alo, ahi, blo, bhi, period) -> np.ndarray:
    """Squared box-box gaps, broadcast (the vector form of the tree's box gap)."""
    g = np.maximum(0.0, np.maximum(blo - ahi, alo - bhi))
    wrap = np.minimum(np.maximum(0.0, np.maximum(blo + period - ahi, alo - bhi - period)),
                      np.maximum(0.0, np.maximum(blo - period - ahi, alo - bhi + period)))
    g = np.where((g > 0.0) & (period > 0.0), np.minimum(g, wrap), g)
    return (g * g).sum(axis=-1)


def may_need(needer: np.ndarray, holder: np.ndarray, period) -> bool:
    """Can a box of ``needer``'s summary reach a particle inside ``holder``'s?"""
    a = needer[needer[:, 6] >= 0.0]
    b = holder[holder[:, 6] >= 0.0]
    if not a.size or not b.size:
        return False
    d2 = _periodic_gap2(a[:, None, 0:3], a[:, None, 3:6], b[None, :, 0:3], b[None, :, 3:6],
                        np.asarray(period))
    r = (a[:, None, 6] + b[None, :, 7]) * (1.0 + 1e-9)
    return bool((d2 < r * r).any())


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
        mine = _summary(groups, tree.start, tree.end, tree.box_lo, tree.box_hi, reach, coef * hh)
        every = dom.allgatherv(mine).reshape(dom.size, SUMMARY_BOXES, 8)
        others = [r for r in range(dom.size) if r != dom.rank]
        sources = [r for r in others if may_need(mine, every[r], period)]
        targets = [r for r in others if may_need(every[r], mine, period)]
        boxes = dom.send_arrays({r: desc for r in sources}, targets, np.float64, (7,))
        hmax = np.empty(tree.n_nodes)
        node_hmax(tree.start, tree.end, tree.next, tree.leaf, hh, hmax)
        self.lists = [np.empty(0, np.int64) for _ in range(dom.size)]
        for r in targets:
            d = boxes[r]
            mark = np.zeros(n, np.bool_)
            mark_within(pos, hh, coef, np.ascontiguousarray(d[:, 0:3]),
                        np.ascontiguousarray(d[:, 3:6]), np.ascontiguousarray(d[:, 6]),
                        tree.start, tree.end, tree.next, tree.leaf, tree.box_lo, tree.box_hi,
                        hmax, period, mark)
            self.lists[r] = np.flatnonzero(mark)
        self.send_counts = np.array([ls.size for ls in self.lists], np.int64)
        got = dom.send_arrays({r: self.send_counts[r:r + 1] for r in targets}, sources, np.int64)
        self.recv_counts = np.zeros(dom.size, np.int64)
        for r, c in got.items():
            self.recv_counts[r] = int(c[0])
        self.n_lower = int(self.recv_counts[:dom.rank].sum())
        self.n_ghosts = int(self.recv_counts.sum())

    def send(self, fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The ghost rows of each own-row array in ``fields`` (point to point, all
        fields in one message per rank pair)."""
        order = np.concatenate(self.lists) if self.lists else np.empty(0, np.int64)
        rows = [np.take(arr, order, axis=0) for arr in fields.values()]  # see permute
        got = self.domain.send_packed(rows, self.send_counts, self.recv_counts)
        return dict(zip(fields, got))

    def reduce_min(self, ghost_values: np.ndarray, own_values: np.ndarray) -> None:
        """The reverse of :meth:`send` (point to point): each rank returns the values
        it holds for its ghost rows (in ghost order) to their owners, which keep the
        smallest: own_values[r] = min(own_values[r], every ghost copy's value)."""
        got = self.domain.send_rows(ghost_values, self.recv_counts, self.send_counts)
        order = np.concatenate(self.lists) if self.lists else np.empty(0, np.int64)
        np.minimum.at(own_values, order, got)
