"""Canonical order: the key cube, the (Morton key, id) sort, the domains of a
step (particles migrate to the rank that owns their key) and the tree of each
rank's own particles. Every rank agrees on the cube and the order, which is
what makes results independent of the rank count."""
from __future__ import annotations

import numpy as np
from numba import njit

from parsph.parallel import Domain
from parsph.parallel.decompose import Decomposition
from parsph.particles import ParticleStore
from parsph.timers import Timers
from parsph.tree import morton_keys, sort_order
from parsph.tree.octree import build_forest
from parsph.tree.groups import GROUP_SIZE


@njit(cache=True)
def wrap_axis(pos, k, lo, period) -> bool:
    """pos[:, k] = lo + (pos[:, k] - lo) mod period for every particle outside
    [lo, lo + period); whether any was. The float modulo costs 1 ms per 32^3
    particles and axis, and block steps wrap at every substep: only the few
    particles that crossed take it."""
    wrapped = False
    hi = lo + period
    for i in range(pos.shape[0]):
        x = pos[i, k]
        if (x < lo) | (x >= hi):
            wrapped = True
            pos[i, k] = lo + (x - lo) % period
    return wrapped


class Ordering:
    """Sorts, migrates and builds the forest of one run's particles."""

    def __init__(self, scene, domain: Domain, timers: Timers) -> None:
        d = scene.domain
        self.domain = domain
        self.timers = timers
        self.period = np.array([d.box_hi[k] - d.box_lo[k] if d.periodic[k] else 0.0
                                for k in range(3)])
        self.box_lo = np.array(d.box_lo, dtype=float)
        self.leaf_size = scene.leaf_size
        # gravity without smoothing lengths: the walk must not widen nodes by h
        self.zero_hmax = scene.gravity is not None and not scene.needs_h
        # no rank boundary may cut a tree leaf or a gravity walk group
        self.decomp = Decomposition(domain, max(self.leaf_size, GROUP_SIZE), d.rebalance)
        self.keys: np.ndarray | None = None

    def wrap_periodic(self, pos: np.ndarray) -> bool:
        """Positions back into the box along its periodic axes (in place); whether
        any moved."""
        wrapped = False
        for k in range(3):
            if self.period[k] > 0:
                wrapped = wrap_axis(pos, k, self.box_lo[k], self.period[k]) or wrapped
        return wrapped

    def key_box(self, store: ParticleStore) -> tuple[np.ndarray, float]:
        """A cube every rank agrees on: the periodic box, or the bounding box."""
        pos = store["pos"]
        # one reduction: the smallest of (lo, -hi) over the ranks (negation is exact)
        # (a column's min is 20x faster than numpy's min along axis 0 of an (n, 3) array)
        ends = np.array([pos[:, k].min(initial=np.inf) for k in range(3)] +
                        [-pos[:, k].max(initial=-np.inf) for k in range(3)])
        ends = self.domain.reduce_array(ends, "min")
        lo, hi = ends[:3], -ends[3:]
        for k in range(3):
            if self.period[k] > 0:
                lo[k], hi[k] = self.box_lo[k], self.box_lo[k] + self.period[k]
        size = float(np.max(hi - lo))
        size = size * (1.0 + 1e-12) if size > 0 else 1.0
        return lo, size

    def sort_and_build(self, store: ParticleStore, ctx) -> ParticleStore:
        """Canonical order, the domains of this step and the tree topology
        (collective); returns the store of this rank's particles (a new one when
        particles migrated) and leaves the trees in ``ctx``."""
        with self.timers("tree"):
            lo, size = self.key_box(store)
            ctx.length_scale = size
            keys = self._sorted_keys(store, lo, size)
            dest = self.decomp.update(keys, store["cost"])
            if self.domain.size > 1 and self.decomp.migrated:
                store = self._migrate(store, dest)
                keys = self._sorted_keys(store, lo, size)
            self.keys = keys
            own_top, firsts, ends = self.decomp.own_top_leaves(keys)
            forest, roots = build_forest(keys, store["pos"], firsts, ends, self.leaf_size)
            if self.zero_hmax:
                forest.hmax[:] = 0.0
            ctx.forest, ctx.roots, ctx.own_top, ctx.keys = forest, roots, own_top, keys
        return store

    @staticmethod
    def _sorted_keys(store: ParticleStore, lo: np.ndarray, size: float) -> np.ndarray:
        keys = morton_keys(store["pos"], lo, size)
        order = sort_order(keys, store["id"])
        store.permute(order)
        return keys[order]

    def _migrate(self, store: ParticleStore, dest: np.ndarray) -> ParticleStore:
        """Send the particles whose key another rank now owns to it (all fields in one
        message per rank pair); the rest stay. The row order does not matter: the
        canonical sort that follows fixes it."""
        dom = self.domain
        leaving = dest != dom.rank
        order = np.flatnonzero(leaving)[np.argsort(dest[leaving], kind="stable")]
        counts = np.bincount(dest[order], minlength=dom.size).astype(np.int64)
        recv = dom.alltoall_counts(counts)
        names = store.names
        moved = dom.send_packed([store[k][order] for k in names], counts, recv)
        stay = ~leaving
        store = ParticleStore.from_arrays({k: np.concatenate([store[k][stay], m])
                                           for k, m in zip(names, moved)})
        dom.n_own = store.n
        return store
