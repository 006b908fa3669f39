"""Block (power-of-two) time steps: kick-drift-kick leapfrog with a step per particle.

A *cycle* takes every particle from one synchronised time t to t + D. On the
cycle's integer timeline of ``TICKS`` ticks each particle has a step of
TICKS / 2^k ticks (its level k) that begins on a multiple of its length:

* at a particle's step boundary it is *active*: its forces are evaluated,
  it gets the closing half kick of the step that ended, picks a new level
  from its time-step criteria and gets the opening half kick of the next;
* between sync points every particle drifts with its half-step velocity, and
  the force evaluation sees inactive neighbours at predicted velocities
  (and internal energies) v + a (t - t_mid), with rho and h (and grad-h's Omega
  and softening term zeta) drifted at the rates their last step measured and
  P, cs recomputed from them by the EOS stage.

An integrator receives the run's :class:`parsph.engine.views.Stepping` face
(``run`` below), never the simulation.

D is the largest step any particle allows, at most 2^block_levels times the
smallest (and never past the next output). A level may fall (shorter step) at any
of the particle's boundaries; it may rise only where the new step's grid
meets the current tick.

Saitoh & Makino (2009, ApJ 697, L99) limiter, in both of its parts, after a
neighbour-criterion limit:

* a particle one of whose neighbours allows less than 1/C of its own step
  (C = block_contrast, default 3; a shock, a hot neighbour) takes that
  neighbour's criterion: its force changes on the neighbour's time scale, not
  on its own;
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

from parsph.integrate.block_arrays import kick_rows, predict_all
from parsph.particles import FIELDS, FieldSpec

#: ticks per cycle: a particle may fall to 40 levels below the cycle length
TICKS = 1 << 40
#: the substeps of a cycle keep the order and tree topology of the last sort (each
#: evaluation refits the boxes) until a particle may have drifted this many of its h
RESORT_DRIFT = 1.0

# the integrator's own fields (described here, next to the scheme that uses them)
for _name, _doc in (("rho_drift", "block time steps: d ln rho/dt of the drift between a "
                     "particle's evaluations, beyond -div v"),
                    ("h_drift", "block time steps: d ln h/dt of the drift, beyond div v / d"),
                    ("omega_drift", "block time steps: d Omega/dt of the drift (grad-h)"),
                    ("zeta_drift", "block time steps: d zeta/dt of the drift (grad-h "
                     "softening term)")):
    FIELDS.setdefault(_name, FieldSpec((), np.float64, None, _doc, dims=(0, 0, -1)))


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


def in_ticks(dt: np.ndarray, tick: float) -> np.ndarray:
    """Steps as whole ticks (at most the cycle), for the limiter's integer minima."""
    return np.minimum(dt / tick, TICKS).astype(np.int64)


def neighbour_limited(dt: np.ndarray, nearest: np.ndarray, contrast: float) -> np.ndarray:
    """dt, or the neighbours' smallest criterion where that is below dt / contrast
    (contrast 0: dt).

    A particle next to a much faster one (the gas ahead of a shock, the cold
    neighbours of a hot blast) feels a force that changes on the neighbour's time
    scale: its own criteria and the Saitoh-Makino ratio let it step 2-4 times
    longer through that change, and the two sides of a pair integrate their
    exchange of energy differently. On Sedov 32^3 that made the energy error 15x
    that of global steps (3.1e-3); this limit makes it 1.6x at contrast 3 (1.45x
    the particle updates) and 0.26x at contrast 2 (1.75x), where block_ratio = 2
    left 4.6x (1.7x the updates)."""
    if contrast <= 0:
        return dt
    return np.where(contrast * nearest < dt, np.minimum(nearest, dt), dt)


class BlockLeapfrog:
    name = "leapfrog.block"
    block = True  # a step of the engine is a cycle of substeps

    def __init__(self, scene) -> None:
        self.scene = scene
        self.energy = scene.energy_equation
        #: grad-h's Omega and the softening term zeta, drifted at the rates their last
        #: step measured (they enter the forces on active neighbours)
        self.linear = (("omega",) if scene.gradh else ()) + \
            (("zeta",) if scene.gradh_softening else ())
        self.fields = ("vpred", "upred", "tick_begin", "tick_end") + \
            (("rho_drift", "h_drift") if scene.hydro is not None else ()) + \
            tuple(name + "_drift" for name in self.linear)
        self.levels = scene.integrator.block_levels
        # the Saitoh-Makino ratio: neighbours' steps differ by at most this factor
        self.ratio = scene.integrator.block_ratio
        # a much faster neighbour's criterion sets the step (0: off)
        self.contrast = scene.integrator.block_contrast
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
        nearest = run.neighbour_min(in_ticks(dts, tick)) * tick
        length = level_lengths(neighbour_limited(dts, nearest, self.contrast), cycle)
        length = np.minimum(length, floor_pow2(self.ratio * run.list_min(length)))
        run.check_dt(dom.min(float(length.min(initial=TICKS))) * tick)
        s = run.store
        s["tick_begin"] = 0
        s["tick_end"] = length
        self._moved = 0.0  # an upper bound of any particle's drift / h since the last sort
        self._kick(run, np.arange(s.n), length, tick)  # opening half kicks
        now = 0
        self.updates = self.substeps = self.woken = 0
        while now < TICKS:
            s = run.store
            nxt = int(dom.min(int(s["tick_end"].min(initial=TICKS))))
            self._drift(run, (nxt - now) * tick)
            now = nxt
            if self._moved > RESORT_DRIFT:
                run.sort_and_build()
                self._moved = 0.0
            s = run.store
            active = np.flatnonzero(s["tick_end"] == now)
            self._predict(run, now, tick)
            drifted = self._drifted(s, active)
            run.evaluate(s["vpred"], s["upred"] if self.energy else None,
                         None if active.size == s.n else active)
            self.updates += active.size
            self.substeps += 1
            self._kick(run, active, s["tick_end"][active] - s["tick_begin"][active], tick)
            self._measure_drift(s, active, drifted, tick)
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
        """Positions, and (with hydro) density and h at their drift rates, so that
        inactive neighbours are seen near their present state (the active ones get
        theirs anew). Positions go straight at the half-step velocity, the path of
        the particle's own kick-drift-kick step: the parabola x + v t + a t^2 / 2,
        closer to the trajectory between a step's ends, made the exact energy of
        Evrard through the bounce (direct gravity, Plummer softening, 2,000
        particles) worse, 6.5e-4 against 9.6e-5 at t = 3."""
        s = run.store
        with run.timers("integrate"):
            s["pos"] += dt * s["vel"]
            self._moved = run.domain.max(self._moved + self._drift_bound(run, dt))
            if "divv" in s:
                rho_rate, h_rate = self._drift_rates(s)
                s["rho"] *= np.exp(dt * rho_rate)
                s["h"] *= np.exp(dt * h_rate)
                for name in self.linear:
                    s[name] += dt * s[name + "_drift"]

    def _drift_bound(self, run, dt: float) -> float:
        """An upper bound of any own particle's drift over dt in units of its h (inf
        without h, and after a periodic wrap: the leaf of a wrapped particle would
        stretch across the box)."""
        s = run.store
        if run.wrap_periodic(s["pos"]) or "h" not in s:
            return np.inf
        with np.errstate(divide="ignore", invalid="ignore"):
            speed = np.sqrt(np.einsum("ij,ij->i", s["vel"], s["vel"])) / s["h"]
        rate = float(speed.max(initial=0.0))
        return dt * rate if rate < np.inf else np.inf  # h = 0 (gravity only): NaN or inf

    def _drift_rates(self, s, rows=slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """d ln rho/dt and d ln h/dt of the drift: the continuity equation (-div v,
        div v / d) plus what it missed over the particle's last step. The SPH density
        with the k-th-neighbour h does not follow the continuity equation exactly: on
        Evrard the continuity-drifted rho and h missed the evaluated ones by O(dt) at
        a step's end (mean |ln rho| 1.4e-3 at courant 0.3, 0.67e-3 at 0.15), an error of
        first order in the forces active neighbours feel and in the energy."""
        divv = s["divv"][rows]
        return s["rho_drift"][rows] - divv, s["h_drift"][rows] + divv / self.scene.domain.dim

    def _drifted(self, s, active: np.ndarray) -> tuple | None:
        """rho, h and their drift rates of the active rows before their evaluation."""
        if "divv" not in s:
            return None
        return (s["rho"][active], s["h"][active]) + self._drift_rates(s, active) + \
            tuple(s[name][active] for name in self.linear)

    def _measure_drift(self, s, active: np.ndarray, drifted: tuple | None, tick: float) -> None:
        """After an evaluation: the next drift of the active rows goes at the mean
        rates of the step that ended, ln(rho_end / rho_begin) / dt (the rate the
        drift took plus what it missed), stored beyond the new continuity rates."""
        if drifted is None:
            return
        rho, h, rho_rate, h_rate = drifted[:4]
        dt = (s["tick_end"][active] - s["tick_begin"][active]) * tick
        for name, before in zip(self.linear, drifted[4:]):
            s[name + "_drift"][active] += (s[name][active] - before) / dt
        divv = s["divv"][active]
        s["rho_drift"][active] = rho_rate + np.log(s["rho"][active] / rho) / dt + divv
        s["h_drift"][active] = h_rate + np.log(s["h"][active] / h) / dt - \
            divv / self.scene.domain.dim

    def _kick(self, run, rows: np.ndarray, length: np.ndarray, tick: float) -> None:
        """Half kicks of ``rows`` over steps of ``length`` ticks."""
        s = run.store
        half = 0.5 * length * tick
        with run.timers("integrate"):
            kick_rows(s["vel"], s["acc"], rows, half)
            if self.energy:
                kick_rows(s["u"].reshape(-1, 1), s["du"].reshape(-1, 1), rows, half)

    def _predict(self, run, now: int, tick: float) -> None:
        """vpred, upred: every particle at tick ``now`` from its half-step values."""
        s = run.store
        with run.timers("integrate"):
            tb, te = s["tick_begin"], s["tick_end"]
            predict_all(s["vel"], s["acc"], tb, te, now, tick, s["vpred"])
            if self.energy:
                predict_all(s["u"].reshape(-1, 1), s["du"].reshape(-1, 1), tb, te, now, tick,
                            s["upred"].reshape(-1, 1))

    def _after_substep(self, run, active: np.ndarray, tick: float) -> None:
        """The effects' hooks for the particles whose steps just ended."""
        s = run.store
        dt = (s["tick_end"][active] - s["tick_begin"][active]) * tick
        run.after_particle_steps(active, dt)

    def _new_steps(self, run, active: np.ndarray, now: int, tick: float) -> None:
        """New steps for the active particles (their criteria or a much shorter
        neighbour's, at most block_ratio times any neighbour's step, on a grid that
        meets ``now``), the wake-ups of their neighbours and their opening kicks."""
        s = run.store
        dts = self._criteria(run)
        nearest = run.list_min(in_ticks(dts, tick)) * tick
        want = level_lengths(neighbour_limited(dts[active], nearest, self.contrast),
                             self.length)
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
            # (the position it drifted with the longer step's velocity stays: moving it
            # onto the shortened step's path changed no measured energy error)
            self._kick(run, rows, end[rows] - s["tick_end"][rows], tick)
            s["tick_end"][rows] = end[rows]
        self.woken += rows.size
