"""Block (power-of-two) time steps: kick-drift-kick leapfrog with a step per particle.

A *cycle* takes every particle from one synchronised time t to t + D. On the
cycle's integer timeline of ``TICKS`` ticks each particle has a step of
TICKS / 2^k ticks (its level k) that begins on a multiple of its length:

* at a particle's step boundary it is *active*: its forces are evaluated,
  it gets the closing half kick of the step that ended, picks a new level
  from its time-step criteria and gets the opening half kick of the next;
* between sync points every particle drifts with its half-step velocity, and
  the force evaluation sees inactive neighbours at predicted velocities
  (and internal energies) v + a (t - t_mid), with rho and h drifted by the
  continuity equation and P, cs recomputed from them by the EOS stage.

An integrator receives the run's :class:`parsph.engine.views.Stepping` face
(``run`` below), never the simulation.

D is the largest step any particle allows, at most 2^block_levels times the
smallest (and never past the next output). A level may fall (shorter step) at any
of the particle's boundaries; it may rise only where the new step's grid
meets the current tick.

Saitoh & Makino (2009, ApJ 697, L99) limiter, in both of its parts:

* a particle takes at most A = block_ratio (default 4) times the step of any neighbour
  (r_ij < support h_ij; without hydro, the members of its gravity walk group),
  both when it picks a new level and at a cycle start;
* when an active particle takes a step shorter than 1/A of an
  inactive neighbour's step, that neighbour is *woken*: its step is cut to
  end at the active particle's next boundary, and its opening kick is
  corrected to the shortened step (Durier & Dalla Vecchia 2012).

Every choice is made per particle from its own values and minima over its
neighbours, so the result does not depend on the number of ranks.
Outputs and checkpoints happen at cycle ends, where every particle is
synchronised, so a restart continues with the same bits.
"""
from __future__ import annotations

import numpy as np

#: ticks per cycle: a particle may fall to 40 levels below the cycle length
TICKS = 1 << 40


def level_lengths(dt: np.ndarray, cycle: float) -> np.ndarray:
    """The longest power-of-two tick lengths whose steps do not exceed dt (at most
    the whole cycle, at least one tick)."""
    with np.errstate(divide="ignore"):
        ratio = cycle / dt
    mant, expo = np.frexp(np.where(ratio > 1.0, ratio, 1.0))
    k = np.where(mant == 0.5, expo - 1, expo).astype(np.int64)  # smallest k: 2^k >= ratio
    k = np.clip(k, 0, 40)
    return np.right_shift(np.int64(TICKS), k)


def floor_pow2(n: np.ndarray) -> np.ndarray:
    """The largest power of two <= n (n >= 1), elementwise."""
    _, expo = np.frexp(n.astype(np.float64))
    return np.left_shift(np.int64(1), (expo - 1).astype(np.int64))


def lowest_bit(tick: int) -> int:
    """The longest step that may begin at ``tick`` (the whole cycle at 0)."""
    return TICKS if tick == 0 else tick & -tick


class BlockLeapfrog:
    name = "leapfrog.block"
    block = True  # a step of the engine is a cycle of substeps
    fields = ("vpred", "upred", "tick_begin", "tick_end")

    def __init__(self, scene) -> None:
        self.scene = scene
        self.energy = scene.energy_equation
        self.levels = scene.integrator.block_levels
        # the Saitoh-Makino ratio: neighbours' steps differ by at most this factor
        self.ratio = scene.integrator.block_ratio
        self.updates = 0  # own particle updates in the last cycle
        self.substeps = 0  # force evaluations in the last cycle
        self.woken = 0  # steps cut short by the limiter in the last cycle

    # ---- one cycle -------------------------------------------------------
    def cycle(self, run, t_left: float) -> float:
        """Advance every particle by one cycle (at most t_left); returns its length."""
        dom = run.domain
        run.sort_and_build()
        dts = self._criteria(run)
        shortest = dom.min(float(dts.min(initial=np.inf)))
        longest = dom.max(float(dts.max(initial=0.0)))
        # the longest step (the particles that take it are then on the top level), at
        # most 2^K times the shortest. Fitting the cycle to the shortest step instead
        # measured worse on capture (461 and 392 evaluations to t = 1 against 344): a
        # pace-setting particle whose dt then shrinks a little must halve its step
        cycle = min(t_left, longest, shortest * 2.0 ** self.levels)
        if self.scene.integrator.dt_max > 0:
            cycle = min(cycle, self.scene.integrator.dt_max)
        self.length, tick = cycle, cycle / TICKS
        length = level_lengths(dts, cycle)
        length = np.minimum(length, floor_pow2(self.ratio * run.neighbour_min(length)))
        run.check_dt(dom.min(float(length.min(initial=TICKS))) * tick)
        s = run.store
        s["tick_begin"] = 0
        s["tick_end"] = length
        self._kick(run, np.arange(s.n), length, tick)  # opening half kicks
        now = 0
        self.updates = self.substeps = self.woken = 0
        while now < TICKS:
            s = run.store
            nxt = int(dom.min(int(s["tick_end"].min(initial=TICKS))))
            self._drift(run, (nxt - now) * tick)
            now = nxt
            run.sort_and_build()
            s = run.store
            active = np.flatnonzero(s["tick_end"] == now)
            self._predict(run, now, tick)
            run.evaluate(s["vpred"], s["upred"] if self.energy else None,
                         None if active.size == s.n else active)
            self.updates += active.size
            self.substeps += 1
            self._kick(run, active, s["tick_end"][active] - s["tick_begin"][active], tick)
            self._after_substep(run, active, tick)
            if now < TICKS:
                self._new_steps(run, active, now, tick)
        return cycle

    # ---- pieces ----------------------------------------------------------
    def _criteria(self, run) -> np.ndarray:
        """Each own particle's largest stable step (the smallest criterion)."""
        dts = list(run.criteria().values())
        n = run.store.n
        return np.minimum.reduce(dts) if dts else np.full(n, np.inf)

    def _drift(self, run, dt: float) -> None:
        """Positions, and (with hydro) density and h by the continuity equation
        d ln rho / dt = -div v, so that inactive neighbours are seen near their
        present state (the active ones get theirs anew)."""
        s = run.store
        with run.timers("integrate"):
            s["pos"] += dt * s["vel"]
            run.wrap_periodic(s["pos"])
            if "divv" in s:
                grow = np.exp(-dt * s["divv"])
                s["rho"] *= grow
                s["h"] *= grow ** (-1.0 / self.scene.domain.dim)

    def _kick(self, run, rows: np.ndarray, length: np.ndarray, tick: float) -> None:
        """Half kicks of ``rows`` over steps of ``length`` ticks."""
        s = run.store
        half = 0.5 * length * tick
        with run.timers("integrate"):
            s["vel"][rows] += half[:, None] * s["acc"][rows]
            if self.energy:
                s["u"][rows] += half * s["du"][rows]

    def _predict(self, run, now: int, tick: float) -> None:
        """vpred, upred: every particle at tick ``now`` from its half-step values."""
        s = run.store
        with run.timers("integrate"):
            ahead = (now - 0.5 * (s["tick_begin"] + s["tick_end"])) * tick
            s["vpred"] = s["vel"] + ahead[:, None] * s["acc"]
            if self.energy:
                s["upred"] = s["u"] + ahead * s["du"]

    def _after_substep(self, run, active: np.ndarray, tick: float) -> None:
        """The effects' hooks for the particles whose steps just ended."""
        s = run.store
        dt = (s["tick_end"][active] - s["tick_begin"][active]) * tick
        run.after_particle_steps(active, dt)

    def _new_steps(self, run, active: np.ndarray, now: int, tick: float) -> None:
        """New steps for the active particles (their criteria, at most block_ratio
        times any neighbour's step, on a grid that meets ``now``), the wake-ups of
        their neighbours and their opening kicks."""
        s = run.store
        want = level_lengths(self._criteria(run)[active], self.length)
        cap = run.list_min(s["tick_end"] - s["tick_begin"])
        want = np.minimum(want, floor_pow2(self.ratio * cap))
        want = np.minimum(want, lowest_bit(now))
        run.check_dt(run.domain.min(float(want.min(initial=TICKS))) * tick)
        s["tick_begin"][active] = now
        s["tick_end"][active] = now + want
        self._wake(run, want, now, tick)
        self._kick(run, active, want, tick)  # opening half kicks

    def _wake(self, run, want: np.ndarray, now: int, tick: float) -> None:
        """Cut the steps of inactive particles that are more than block_ratio times
        an active neighbour's new step: they end at that neighbour's next boundary."""
        s = run.store
        shortest = run.scatter_min(want)
        end = np.minimum(s["tick_end"], now + shortest)
        woken = (s["tick_begin"] < now) & (end < s["tick_end"]) & \
            (s["tick_end"] - s["tick_begin"] > self.ratio * shortest)
        rows = np.flatnonzero(woken)
        if rows.size:
            # the opening kick was for the whole step: take back the part past the new end
            self._kick(run, rows, end[rows] - s["tick_end"][rows], tick)
            s["tick_end"][rows] = end[rows]
        self.woken += rows.size
