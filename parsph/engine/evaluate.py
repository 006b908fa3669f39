"""One force evaluation: the effects' stages in ``STAGE_ORDER`` with the work
store entered before the neighbour lists and refreshed before the force, and
the time-step criteria each effect and the integrator's force and cooling
limits give every particle."""
from __future__ import annotations

import math

import numpy as np

from parsph.effects import STAGE_ORDER
from parsph.integrate.timestep import cooling_dts, force_dts
from parsph.particles import ParticleStore

#: the timer each stage is booked to
STAGE_TIMER = {"smoothing": "smoothing", "neighbours": "neighbours", "density": "density",
               "eos": "eos", "switches": "eos", "force": "force", "gravity": "gravity",
               "external": "force"}


class Evaluator:
    """Runs the stages of a scene's effects and collects their time steps."""

    def __init__(self, scene, effects, ctx, work, timers) -> None:
        self.scene = scene
        self.effects = effects
        self.ctx = ctx
        self.work = work
        self.timers = timers
        self.accumulated = list(dict.fromkeys(f for e in effects for f in e.accumulates))
        self.hydro = any("neighbours" in e.stages() for e in effects)
        self.stages = [(stage, [e.stages()[stage] for e in effects if stage in e.stages()])
                       for stage in STAGE_ORDER]

    def evaluate(self, store: ParticleStore, keys: np.ndarray, vel: np.ndarray,
                 u: np.ndarray | None, active: np.ndarray | None = None) -> None:
        """All stages at the current positions, with velocities (and u) at the force
        time, for every own particle or (block time steps) the own rows ``active``:
        the others keep their values and serve only as neighbours and sources."""
        ctx, work = self.ctx, self.work
        work.set_force_time(vel, u)
        ctx.set_active(active, store.n)
        work.leave(store, ctx)
        with self.timers("tree"):
            ctx.forest.refit(store["pos"])
        ctx.cost = np.zeros(store.n, np.int64)
        for name in self.accumulated:
            store[name][ctx.rows] = 0.0
        for e in self.effects:
            e.prepare(ctx)
        for stage, fns in self.stages:
            if ctx.distributed and self.hydro and stage == "neighbours":
                work.enter(store, ctx, keys, None)
            if ctx.distributed and stage == "force":
                work.refresh(ctx)
            for fn in fns:
                with self.timers(STAGE_TIMER[stage]):
                    fn(ctx)
                    ctx.put_back()
        work.leave(store, ctx)
        store["cost"][ctx.rows] = 1 + ctx.cost[ctx.rows]
        ctx.evaluated = True

    def particle_timesteps(self, store: ParticleStore, own: slice) -> dict[str, np.ndarray]:
        """Each criterion's largest stable step for every own particle (after an
        evaluation): the effects' own (Courant, gravity, ...), force and cooling."""
        ip = self.scene.integrator
        n = own.stop - own.start
        out = {}
        for e in self.effects:
            dt = e.timesteps(self.ctx)
            scalar = e.timestep(self.ctx) if dt is None else None
            if dt is not None or scalar < math.inf:  # an effect may only give one number
                out[e.name] = dt if dt is not None else np.full(n, scalar)
        if "h" in store:
            out["force"] = force_dts(store["h"][own], store["acc"][own], ip.force_factor)
        if self.scene.energy_equation:
            out["cooling"] = cooling_dts(store["u"][own], store["du"][own], ip.energy_factor)
        return out
