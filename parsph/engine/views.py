"""The narrow faces of a run: what an integrator may do to it (:class:`Stepping`)
and what the output, the diagnostics, the snapshots and the checkpoints may
read of it (:class:`RunView`). Neither hands out the simulation itself."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from parsph.particles import ParticleStore


@dataclass
class Clock:
    """Where a run is in time."""

    t: float = 0.0
    step_count: int = 0
    dt_next: float = 0.0  # the integrator's suggestion for the next step (0: none)
    dt_history: list = field(default_factory=list)


class ClockFace:
    """The clock's figures as attributes of the object that has ``clock``."""

    clock: Clock

    @property
    def t(self) -> float:
        return self.clock.t

    @property
    def step_count(self) -> int:
        return self.clock.step_count

    @property
    def dt_history(self) -> list:
        return self.clock.dt_history


class Stepping:
    """An integrator's handle on a run: the particles, the force evaluation, the
    time-step criteria and (block steps) the limiter's neighbour minima."""

    def __init__(self, sim) -> None:
        self._sim = sim
        self.timers = sim.timers
        self.domain = sim.domain
        self.wrap_periodic = sim.order.wrap_periodic

    @property
    def store(self) -> ParticleStore:
        """This rank's particles (a new store after particles migrated)."""
        return self._sim.store

    def sort_and_build(self) -> None:
        """Canonical order, domains and trees anew (collective)."""
        self._sim.sort_and_build()

    def evaluate(self, vel: np.ndarray, u: np.ndarray | None,
                 active: np.ndarray | None = None) -> None:
        """A force evaluation with v (and u) at the force time, of ``active`` or all."""
        self._sim.evaluate(vel, u, active)

    def criteria(self) -> dict[str, np.ndarray]:
        """Each time-step criterion's largest stable step per own particle."""
        return self._sim.particle_timesteps()

    def check_dt(self, dt: float) -> None:
        """Stop the run with a diagnosis if dt fell below the floor."""
        self._sim.check_dt(dt)

    def neighbour_min(self, values: np.ndarray) -> np.ndarray:
        return self._sim.minima.neighbour_min(self._sim.store, self._sim.order.keys, values)

    def list_min(self, values: np.ndarray) -> np.ndarray:
        return self._sim.minima.list_min(self._sim.store, values)

    def scatter_min(self, values: np.ndarray) -> np.ndarray:
        return self._sim.minima.scatter_min(self._sim.store, values)

    def after_particle_steps(self, rows: np.ndarray, dt: np.ndarray) -> None:
        """The effects' hooks for the own rows whose steps (of lengths dt) just ended."""
        for e in self._sim.effects:
            e.after_particle_steps(self._sim.ctx, rows, dt)


class RunView(ClockFace):
    """What output, diagnostics, snapshots and checkpoints read of a run."""

    def __init__(self, sim) -> None:
        self._sim = sim
        self.scene = sim.scene
        self.domain = sim.domain
        self.units = sim.units
        self.timers = sim.timers
        self.fields = sim.fields
        self.integrator = sim.integrator
        self.clock = sim.clock

    @property
    def store(self) -> ParticleStore:
        return self._sim.store

    @property
    def rebalances(self) -> int:
        return self._sim.order.decomp.rebalances

    def pipeline(self) -> dict:
        return self._sim.pipeline()

    def energies(self) -> list[dict[str, float]]:
        """Each effect's contributions to the energy diagnostics (this rank's share)."""
        return [e.energies(self._sim.ctx) for e in self._sim.effects]

    def checkpoint_state(self) -> dict:
        return self._sim.checkpoint_state()
