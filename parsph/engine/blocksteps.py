"""Minima over neighbours, for the block-step limiter (Saitoh & Makino 2009):
a particle's step may be at most a ratio times any neighbour's. The
neighbours are those of the neighbour lists (hydro) or, without them, the
members of a particle's gravity walk group, which no rank boundary cuts."""
from __future__ import annotations

import numpy as np

from parsph.integrate.block import TICKS
from parsph.particles import ParticleStore
from parsph.tree.groups import GROUP_SIZE, list_minimum, scatter_minimum, walk_groups


class NeighbourMinima:
    """The limiter's reductions along neighbour lists, in both directions."""

    def __init__(self, effects, ctx, work, timers) -> None:
        self.lists = next((e for e in effects if "neighbours" in e.stages()), None)
        self.ctx = ctx
        self.work = work
        self.timers = timers

    def _group_min(self, store: ParticleStore, values: np.ndarray) -> np.ndarray:
        """The smallest of ``values`` over each own particle's walk group."""
        f = self.ctx.forest
        groups = walk_groups(f.leaf, f.start, f.end, f.next, 0, store.n, GROUP_SIZE)
        if groups.shape[0] == 0:
            return values.copy()
        return np.repeat(np.minimum.reduceat(values, groups[:, 0]), groups[:, 1] - groups[:, 0])

    def neighbour_min(self, store: ParticleStore, keys: np.ndarray,
                      values: np.ndarray) -> np.ndarray:
        """For every own particle the smallest of ``values`` (int64 per own row) over
        its neighbours and itself, from fresh lists of all own particles (collective)."""
        if self.lists is None:
            return self._group_min(store, values)
        ctx, work = self.ctx, self.work
        ctx.set_active(None, 0)
        work.set_force_time(store["vel"], store["u"] if "u" in store else None)
        work.leave(store, ctx)
        if ctx.distributed:
            work.enter(store, ctx, keys, None)
        ctx.cost = np.zeros(store.n, np.int64)
        with self.timers("neighbours"):
            self.lists.neighbours(ctx)
        work.leave(store, ctx)
        return self.list_min(store, values)

    def list_min(self, store: ParticleStore, values: np.ndarray) -> np.ndarray:
        """For each target of the last force evaluation the smallest of ``values``
        (int64 per own row) along its neighbour list (collective)."""
        if self.lists is None:
            return self._group_min(store, values)[self.ctx.targets]
        return list_minimum(self.ctx.nbr_off, self.ctx.nbr_idx,
                            self.work.with_ghosts(self.ctx, values))

    def scatter_min(self, store: ParticleStore, values: np.ndarray) -> np.ndarray:
        """The reverse: for each own particle the smallest ``values[t]`` of the targets t
        of the last evaluation whose lists hold it, TICKS where none does (collective)."""
        ctx, n, halo = self.ctx, store.n, self.work.halo
        if self.lists is None:
            work = np.full(n, TICKS, np.int64)
            work[ctx.targets] = values
            return self._group_min(store, work)
        nl = halo.n_lower if ctx.distributed else 0
        work = np.full(n + (halo.n_ghosts if ctx.distributed else 0), TICKS, np.int64)
        scatter_minimum(ctx.nbr_off, ctx.nbr_idx, values, work)
        own = work[nl:nl + n].copy()
        if ctx.distributed:
            with self.timers("exchange"):
                halo.reduce_min(np.concatenate([work[:nl], work[nl + n:]]), own)
        return own
