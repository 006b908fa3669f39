"""Domain decomposition: contiguous Morton-key ranges balanced by measured cost.

A rank owns the keys in ``[S_r, S_{r+1})`` for splitter keys S_1 <= ... <= S_{P-1}.
Splitters are chosen from *cell statistics*: for a list of Morton cells
(level, prefix), the global particle count, cost (interactions in the last
force evaluation), smallest and largest key, summed over the ranks with a few
small allreduces. A rebalance refines cells level by level until every cell
holds at most ``frac`` of a rank's share of the cost (or cannot be split),
then cuts the cells' Morton sequence at the cost quantiles.

Two rules keep results independent of the rank count (DESIGN.md section 4):

* A boundary never cuts a tree node of at most ``G`` particles (``G`` = the
  larger of the leaf size and the gravity group size). For the two particles
  a < S <= c either side of a splitter this holds exactly when their lowest
  common Morton cell holds more than G particles; a splitter that breaks it
  (particles moved) forces a rebalance, whose cuts between refined cells keep
  it by construction.
* The tree nodes that span several ranks (the *top tree*) are rebuilt on every
  rank from the same statistics with the same splitting rule as
  :func:`parsph.tree.octree.build_tree`, so they are the nodes of the serial
  tree. Their children that lie within one rank are the *top leaves*; the
  owner builds the serial subtree below each of them from its own keys.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DIGITS = 21  # 3-bit Morton digits per key
KEY_END = np.uint64(1 << 63)  # one past the largest key
INT_MAX = np.iinfo(np.int64).max


def _shift(level: int) -> int:
    return 3 * (DIGITS - level)


def cell_bounds(cells: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """Inclusive key bounds [lo, hi] of Morton cells (level, prefix)."""
    lo = np.array([p << _shift(lv) for lv, p in cells], dtype=np.uint64)
    hi = np.array([((p + 1) << _shift(lv)) - 1 for lv, p in cells], dtype=np.uint64)
    return lo, hi


def top_digit(a: int, b: int) -> int:
    """Most significant digit (0..20) where keys a and b differ, -1 if equal."""
    x = int(a) ^ int(b)
    return (x.bit_length() - 1) // 3 if x else -1


@dataclass
class CellStats:
    cells: list[tuple[int, int]]
    count: np.ndarray
    cost: np.ndarray
    kmin: np.ndarray  # int64, INT_MAX when empty
    kmax: np.ndarray  # int64, -1 when empty

    def lookup(self) -> dict[tuple[int, int], int]:
        return {c: i for i, c in enumerate(self.cells)}


def cell_stats(domain, keys: np.ndarray, cost_prefix: np.ndarray,
               cells: list[tuple[int, int]]) -> CellStats:
    """Global statistics of ``cells`` (collective; ``keys`` sorted, this rank's)."""
    lo, hi = cell_bounds(cells)
    a = np.searchsorted(keys, lo, side="left")
    b = np.searchsorted(keys, hi, side="right")
    count = (b - a).astype(np.int64)
    cost = cost_prefix[b] - cost_prefix[a]
    some = count > 0
    kmin = np.where(some, keys[np.minimum(a, keys.size - 1)].astype(np.int64) if keys.size else 0,
                    INT_MAX)
    kmax = np.where(some, keys[np.maximum(b - 1, 0)].astype(np.int64) if keys.size else 0, -1)
    n = len(cells)
    sums = domain.reduce_array(np.concatenate([count, cost]), "sum")
    mins = domain.reduce_array(np.concatenate([kmin, -kmax]), "min")
    return CellStats(cells, sums[:n], sums[n:], mins[:n], -mins[n:])


def children(cell: tuple[int, int]) -> list[tuple[int, int]]:
    lv, p = cell
    return [(lv + 1, 8 * p + d) for d in range(8)]


def refine_cells(domain, keys, cost_prefix, G: int, piece: float) -> CellStats:
    """The Morton sequence of cells after refining every cell that costs more
    than ``piece`` and holds more than G distinct-keyed particles."""
    stats = cell_stats(domain, keys, cost_prefix, [(0, 0)])
    front = [(stats.cells[0], int(stats.count[0]), int(stats.cost[0]),
              int(stats.kmin[0]), int(stats.kmax[0]))]
    while True:
        split = [f for f in front if f[2] > piece and f[1] > G and f[3] < f[4]
                 and f[0][0] < DIGITS]
        if not split:
            break
        kids = [c for f in split for c in children(f[0])]
        st = cell_stats(domain, keys, cost_prefix, kids)
        row = {c: (int(st.count[i]), int(st.cost[i]), int(st.kmin[i]), int(st.kmax[i]))
               for i, c in enumerate(st.cells)}
        chosen = {f[0] for f in split}
        new = []
        for f in front:
            if f[0] in chosen:
                new += [(c,) + row[c] for c in children(f[0]) if row[c][0] > 0]
            else:
                new.append(f)
        front = new
    return CellStats([f[0] for f in front], np.array([f[1] for f in front], np.int64),
                     np.array([f[2] for f in front], np.int64),
                     np.array([f[3] for f in front], np.int64),
                     np.array([f[4] for f in front], np.int64))


def cut_sequence(front: CellStats, nranks: int) -> np.ndarray:
    """Splitters at the cell boundaries nearest to the cost quantiles r/P."""
    cum = np.concatenate(([0], np.cumsum(front.cost)))
    total = cum[-1]
    lo, _ = cell_bounds(front.cells)
    starts = np.concatenate((lo, [KEY_END]))
    out = np.empty(nranks - 1, np.uint64)
    k_prev = 0
    for r in range(1, nranks):
        target = total * r / nranks
        k = int(np.searchsorted(cum, target))
        if k > 0 and abs(cum[k - 1] - target) <= abs(cum[min(k, cum.size - 1)] - target):
            k -= 1
        k = max(k, k_prev)
        out[r - 1] = starts[k]
        k_prev = k
    return out


def boundary_cells(splitters: np.ndarray) -> list[tuple[int, int]]:
    """The Morton cells containing a splitter at every level, and their children."""
    cells = {(0, 0)}
    for s in np.unique(splitters):
        s = int(s)
        if s <= 0 or s >= int(KEY_END):
            continue
        for lv in range(DIGITS):
            c = (lv, s >> _shift(lv))
            cells.add(c)
            cells.update(children(c))
    return sorted(cells, key=lambda c: (c[1] << _shift(c[0]), c[0]))


def boundary_neighbours(domain, keys: np.ndarray, splitters: np.ndarray):
    """Global largest key below and smallest key at or above every splitter."""
    i = np.searchsorted(keys, splitters, side="left")
    below = np.where(i > 0, keys[np.maximum(i - 1, 0)].astype(np.int64) if keys.size else -1, -1)
    above = np.where(i < keys.size, keys[np.minimum(i, keys.size - 1)].astype(np.int64)
                     if keys.size else INT_MAX, INT_MAX)
    both = domain.reduce_array(np.concatenate([-below, above]), "min")
    return -both[:splitters.size], both[splitters.size:]


def splitters_valid(stats: CellStats, splitters, below, above, G: int) -> bool:
    """No splitter cuts a Morton cell of at most G particles (see module doc)."""
    where = stats.lookup()
    for s, a, c in zip(splitters, below, above):
        if a < 0 or c == INT_MAX:
            continue  # nothing on one side
        g = top_digit(a, c)
        level = DIGITS - 1 - g
        cell = (level, int(s) >> _shift(level))
        if int(stats.count[where[cell]]) <= G:
            return False
    return True


@dataclass
class TopTree:
    """The nodes spanning several ranks and their single-rank children (top
    leaves), in depth-first pre-order with ``next`` pointers."""

    kmin: np.ndarray
    kmax: np.ndarray
    count: np.ndarray
    leaf: np.ndarray
    owner: np.ndarray  # owning rank of a top leaf (-1 for spanning nodes)
    next: np.ndarray

    @property
    def n_nodes(self) -> int:
        return self.kmin.size


def build_top_tree(stats: CellStats, splitters: np.ndarray, G: int) -> TopTree:
    """The top tree from the statistics of :func:`boundary_cells` (the same on every rank)."""
    where = stats.lookup()
    sp = [int(s) for s in splitters]
    rows: list[list[int]] = []

    def visit(kmin: int, kmax: int, count: int) -> None:
        me = len(rows)
        rows.append([kmin, kmax, count, 1, -1, 0])
        if not any(kmin < s <= kmax for s in sp):
            rows[me][4] = int(np.searchsorted(splitters, np.uint64(kmin), side="right"))
        else:
            g = top_digit(kmin, kmax)
            if g < 0 or count <= G:
                raise AssertionError("a rank boundary cuts a small tree node")
            rows[me][3] = 0
            base = (kmin >> (3 * (g + 1))) << 3
            for d in range(8):
                i = where[(DIGITS - g, base + d)]
                if stats.count[i] > 0:
                    visit(int(stats.kmin[i]), int(stats.kmax[i]), int(stats.count[i]))
        rows[me][5] = len(rows)

    r = where[(0, 0)]
    if stats.count[r] > 0:
        visit(int(stats.kmin[r]), int(stats.kmax[r]), int(stats.count[r]))
    a = np.array(rows, dtype=np.int64).reshape(-1, 6)
    return TopTree(a[:, 0], a[:, 1], a[:, 2], a[:, 3].astype(bool), a[:, 4], a[:, 5])


class Decomposition:
    """Splitters kept from step to step; rebalanced when the predicted cost
    imbalance exceeds ``threshold`` or a boundary became invalid."""

    def __init__(self, domain, G: int, threshold: float, frac: float = 0.04) -> None:
        self.domain = domain
        self.G = G
        self.threshold = threshold
        self.frac = frac
        self.splitters: np.ndarray | None = None
        self.rebalances = 0
        self.imbalance = 1.0
        self.migrated = 0  # particles that changed rank in the last update
        self.migrated_total = 0
        self.top: TopTree | None = None

    def _rank_costs(self, keys, cost) -> tuple[np.ndarray, np.ndarray, int]:
        """(every rank's cost under the current splitters, each own particle's rank
        under them, how many particles change rank): one reduction."""
        edges = np.searchsorted(keys, self.splitters, side="left")
        cp = np.concatenate(([0], np.cumsum(cost)))
        b = np.concatenate(([0], edges, [keys.size]))
        dest = np.searchsorted(self.splitters, keys, side="right")
        mine = np.append(cp[b[1:]] - cp[b[:-1]], np.count_nonzero(dest != self.domain.rank))
        sums = self.domain.reduce_array(mine.astype(np.int64), "sum")
        return sums[:-1], dest, int(sums[-1])

    def update(self, keys: np.ndarray, cost: np.ndarray) -> np.ndarray:
        """Splitters and top tree for this step's (sorted, own) keys; returns the
        destination rank of each own particle (collective)."""
        dom = self.domain
        P = dom.size
        cp = np.concatenate(([0], np.cumsum(cost))).astype(np.int64)
        need, costs = self.splitters is None, None
        if not need:
            costs, dest, migrated = self._rank_costs(keys, cost)
            need = costs.mean() > 0 and costs.max() / costs.mean() > self.threshold
        stats = None
        if not need:
            stats = cell_stats(dom, keys, cp, boundary_cells(self.splitters))
            below, above = boundary_neighbours(dom, keys, self.splitters)
            need = not splitters_valid(stats, self.splitters, below, above, self.G)
        if need:
            total = int(dom.reduce_array(np.array([cp[-1]], np.int64), "sum")[0])
            front = refine_cells(dom, keys, cp, self.G, self.frac * total / P)
            self.splitters = cut_sequence(front, P)
            self.rebalances += 1
            stats = cell_stats(dom, keys, cp, boundary_cells(self.splitters))
            costs, dest, migrated = self._rank_costs(keys, cost)  # under the new splitters
        self.imbalance = float(costs.max() / costs.mean()) if costs.mean() > 0 else 1.0
        self.top = build_top_tree(stats, self.splitters, self.G)
        self.migrated = migrated
        self.migrated_total += self.migrated
        return dest

    def own_top_leaves(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(top-tree node index, first, end) of this rank's top leaves in its sorted keys."""
        t = self.top
        mine = np.flatnonzero(t.leaf & (t.owner == self.domain.rank))
        a = np.searchsorted(keys, t.kmin[mine].astype(np.uint64), side="left")
        b = np.searchsorted(keys, t.kmax[mine].astype(np.uint64), side="right")
        if int((b - a).sum()) != keys.size or not np.array_equal(b - a, t.count[mine]):
            raise AssertionError("the top leaves do not tile the owned particles")
        return mine, a, b
