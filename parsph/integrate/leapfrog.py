"""Kick-drift-kick leapfrog. The force evaluation after the drift sees the
velocities and internal energies *predicted* to the force time,
v_pred = v_{n+1/2} + a_n dt/2 and u_pred = u_{n+1/2} + du_n dt/2, so that
viscosity and du/dt are not evaluated with half-step values (which costs
energy conservation at order dt^2, as GADGET notes).

``step(run, dt)`` receives the run's :class:`parsph.engine.views.Stepping` face."""
from __future__ import annotations


class Leapfrog:
    name = "leapfrog"
    block = False  # one step for every particle
    fields = ("vpred", "upred")
    evaluations_per_step = 1

    def __init__(self, scene) -> None:
        self.scene = scene
        self.energy = scene.energy_equation

    def step(self, run, dt: float) -> tuple[bool, float]:
        """Advance by dt. Returns (accepted, suggested next dt or 0)."""
        s = run.store
        v, a = s["vel"], s["acc"]
        with run.timers("integrate"):
            v += 0.5 * dt * a
            if self.energy:
                s["u"] += 0.5 * dt * s["du"]
            s["pos"] += dt * v
            run.wrap_periodic(s["pos"])
            s["vpred"] = v + 0.5 * dt * a
            if self.energy:
                s["upred"] = s["u"] + 0.5 * dt * s["du"]
        run.evaluate(s["vpred"], s["upred"] if self.energy else None)
        with run.timers("integrate"):
            v += 0.5 * dt * s["acc"]
            if self.energy:
                s["u"] += 0.5 * dt * s["du"]
        return True, 0.0
