"""The work store of a force evaluation on several ranks: the own rows with the
ghosts of the neighbouring domains around them, in key order, and the tree
over all of them.

``enter`` builds it (the ghosts bring the fields the effects read of their
neighbours and that exist before the density stage), ``refresh`` sends the
ghosts what the density-to-switch stages gave their owners, ``leave`` copies
the own rows back and points the context at the plain store again. Which
fields travel follows from the effects' ``neighbour_reads`` and ``writes``."""
from __future__ import annotations

import numpy as np

from parsph.parallel import Domain
from parsph.parallel.essential import GravityExchange
from parsph.parallel.halo import Halo
from parsph.particles import ParticleStore
from parsph.timers import Timers
from parsph.tree import build_tree

#: stages that write during the evaluation, before the pair force reads
BEFORE_FORCE = ("density", "eos", "switches")
#: the fields a ghost has in the work store besides what travels on request
IDENTITY = ("pos", "id")
#: fields the ghosts take at their force-time values rather than from the store
FORCE_TIME = ("vel", "u")


def neighbour_fields(effects) -> tuple[list[str], list[str]]:
    """(fields the ghosts need when the work store is made, fields to refresh
    between the density and force stages): what some effect reads of its
    neighbours, split by whether a stage of this evaluation writes it first."""
    read = dict.fromkeys(f for e in effects for f in e.neighbour_reads)
    written = dict.fromkeys(f for e in effects for st in BEFORE_FORCE
                            for f in e.writes.get(st, ()))
    later = {f for e in effects for st in ("force", "gravity", "external")
             for f in e.writes.get(st, ())}
    at_entry = [f for f in read if f not in written and f not in later and f not in IDENTITY]
    refresh = [f for f in written if f in read]
    return at_entry, refresh


class WorkStore:
    """Enters, refreshes and leaves the halo of one rank's particles."""

    def __init__(self, effects, domain: Domain, timers: Timers, period: np.ndarray,
                 leaf_size: int) -> None:
        self.domain = domain
        self.timers = timers
        self.period = period
        self.leaf_size = leaf_size
        self.halo = Halo(domain)
        self.gravity_exchange = GravityExchange(domain)
        self.entry_fields, self.refresh_fields = neighbour_fields(effects)
        self.active = False  # ctx.store is a work store of own rows plus ghosts
        self.vel_own = self.u_own = None  # the own rows' force-time values

    def set_force_time(self, vel: np.ndarray | None, u: np.ndarray | None) -> None:
        self.vel_own, self.u_own = vel, u

    def enter(self, S: ParticleStore, ctx, keys: np.ndarray, radius: np.ndarray | None,
              extra: tuple[str, ...] = ()) -> None:
        """Make ctx.store own particles plus the ghosts within ``radius`` of them
        (or, for None, every particle within a kernel support), sorted. The ghosts
        bring pos and id, the ``extra`` fields, and for None the entry fields."""
        self.leave(S, ctx)
        h = S["h"] if "h" in S else None
        with self.timers("exchange"):
            self.halo.select(ctx.forest, S["pos"], h, self.period, radius,
                             ctx.support * ctx.reach)
            fields = {"pos": S["pos"], "key": keys, "id": S["id"]} | {f: S[f] for f in extra}
            if radius is None:
                fields.update(self._entry_values(S))
            g = self.halo.send(fields)
            nl, n = self.halo.n_lower, S.n
            W = ParticleStore(n + self.halo.n_ghosts, S.names)
            for f in S.names:
                W[f][nl:nl + n] = S[f]
            for f in g:
                if f in W and f not in FORCE_TIME:
                    W[f][:nl], W[f][nl + n:] = g[f][:nl], g[f][nl:]
            keys = np.concatenate([g["key"][:nl], keys, g["key"][nl:]])
        with self.timers("tree"):
            ctx.tree = build_tree(keys, W["pos"], self.leaf_size)
        ctx.store, ctx.lo, ctx.hi = W, nl, nl + n
        self.active = True
        ctx.set_targets()
        if radius is None:  # the stages from the neighbour lists on read v_j (and u_j)
            ctx.vel = self._with_ghosts(g, "vel", self.vel_own, nl)
            ctx.u = self._with_ghosts(g, "u", self.u_own, nl)
        self.domain.exchange_counts["ghosts"] = self.halo.n_ghosts

    def _entry_values(self, S: ParticleStore) -> dict:
        """The own rows' values of the fields the ghosts bring at entry."""
        out = {}
        for f in self.entry_fields:
            if f == "vel":
                out[f] = self.vel_own
            elif f == "u":
                if self.u_own is not None:
                    out[f] = self.u_own
            elif f in S:
                out[f] = S[f]
        return out

    def _with_ghosts(self, g: dict, name: str, own, nl: int):
        """A force-time field over the work store's rows (zeros for ghosts that did
        not bring it: nothing reads them)."""
        if own is None:
            return None
        if name in g:
            return np.concatenate([g[name][:nl], own, g[name][nl:]])
        tail = np.zeros((self.halo.n_ghosts - nl,) + own.shape[1:])
        return np.concatenate([np.zeros((nl,) + own.shape[1:]), own, tail])

    def refresh(self, ctx) -> None:
        """Send the ghosts the values the density-to-switch stages gave them."""
        names = [f for f in self.refresh_fields if f in ctx.store]
        if not self.active or not names:
            return
        with self.timers("exchange"):
            g = self.halo.send({f: ctx.store[f][ctx.own] for f in names})
            for f in names:
                ctx.store[f][:ctx.lo], ctx.store[f][ctx.hi:] = g[f][:ctx.lo], g[f][ctx.lo:]

    def leave(self, S: ParticleStore, ctx) -> None:
        """Copy the own rows of a work store back and point the context at the store."""
        if self.active:
            for f in S.names:
                S[f][...] = ctx.store[f][ctx.lo:ctx.hi]
            self.active = False
        ctx.store, ctx.lo, ctx.hi = S, 0, S.n
        ctx.set_targets()
        ctx.tree = ctx.forest
        if self.vel_own is not None:
            ctx.vel, ctx.u = self.vel_own, self.u_own

    def with_ghosts(self, ctx, values: np.ndarray) -> np.ndarray:
        """Own-row values followed into the rows of the last work store (own + ghosts)."""
        if not ctx.distributed:
            return values
        with self.timers("exchange"):
            g = self.halo.send({"v": values})["v"]
        nl = self.halo.n_lower
        return np.concatenate([g[:nl], values, g[nl:]])

    def essential_tree(self, decomp, ctx, pos, mass, hg, aold, walk):
        """The gravity walk's tree: own subtrees with the imported nodes (collective)."""
        with self.timers("exchange"):
            t = self.gravity_exchange.build(decomp.top, ctx.forest, ctx.own_top, ctx.roots,
                                            pos, mass, hg, aold, walk)
        self.domain.exchange_counts["imported nodes"] = t.imported_nodes
        self.domain.exchange_counts["imported particles"] = t.imported_particles
        return t

    def gather_all(self, pos, mass, hg):
        """Every particle's pos, mass, hg and this rank's offset (direct gravity)."""
        with self.timers("exchange"):
            return (self.domain.allgatherv(pos), self.domain.allgatherv(mass),
                    self.domain.allgatherv(hg), self.domain.owned_offset())
