"""The simulation: one run of one scene on the ranks of a communicator. It puts
the parts together (ordering, work store, evaluator, neighbour minima, output)
and owns the step loop, its stop conditions and the signals that end a run
with a checkpoint."""
from __future__ import annotations

import math
import signal
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import parsph.engine.health as health
import parsph.engine.restart as restart
from parsph.engine.assembly import assemble, declared_fields, initial_store, my_share, pipeline
from parsph.engine.blocksteps import NeighbourMinima
from parsph.engine.context import ForceContext
from parsph.engine.evaluate import Evaluator
from parsph.engine.order import Ordering
from parsph.engine.views import Clock, ClockFace, RunView, Stepping
from parsph.engine.workstore import WorkStore
from parsph.errors import RunError, SceneError
from parsph.integrate import make_integrator
from parsph.parallel import Domain
from parsph.particles import ParticleStore
from parsph.timers import Timers
from parsph.units import Units

#: signals that end a run with a checkpoint (job schedulers send them before the limit)
STOP_SIGNALS = (signal.SIGTERM, signal.SIGUSR1)


@contextmanager
def noting_stop_signals(caught: list):
    """Within the block a STOP_SIGNALS signal is appended to ``caught`` instead of
    ending the process (the main thread only; elsewhere nothing changes)."""
    handlers = {}
    for sig in STOP_SIGNALS:
        try:
            handlers[sig] = signal.signal(sig, lambda signum, frame: caught.append(signum))
        except ValueError:  # not the main thread: no signal handling
            pass
    try:
        yield caught
    finally:
        for sig, h in handlers.items():
            signal.signal(sig, h)


def _start_threads(n: int) -> None:
    """numba's thread pool for [run] threads = n (at most the machine's cores)."""
    import numba

    if n > numba.config.NUMBA_NUM_THREADS:
        raise SceneError(f"run.threads = {n}, but numba has {numba.config.NUMBA_NUM_THREADS} "
                         "threads here (set NUMBA_NUM_THREADS or use fewer)")
    numba.set_num_threads(n)


@dataclass
class RunResult:
    steps: int
    t: float
    wall: float
    updates_per_second: float  # every rank's particle updates per second of step time
    dt_history: list = field(default_factory=list)
    stopped: str = "end"  # or "signal": a checkpoint was written and the run stopped


class Simulation(ClockFace):
    """One run of one scene on the ranks of ``comm``."""

    def __init__(self, scene, comm=None, out_dir: str | Path | None = None,
                 quiet: bool = False, store: ParticleStore | None = None,
                 overwrite: bool = True, store_is_share: bool = False) -> None:
        from parsph.io.output import RunOutput

        self.scene = scene
        self.domain = Domain(comm)
        self.timers = Timers()
        self.effects = assemble(scene)
        self.integrator = make_integrator(scene)
        self.fields = declared_fields(scene, self.effects, self.integrator)
        self.order = Ordering(scene, self.domain, self.timers)
        # each rank generates only its equal share of the initial conditions (a
        # store passed in whole is cut to it); the first sort moves every particle
        # to its domain
        if store is None:
            store = initial_store(scene, self.fields, self.order.wrap_periodic, self.domain)
        elif not store_is_share:
            store = my_share(store, self.domain)
        self.store = store
        self.domain.n_own = store.n
        self.ctx = ForceContext(store, self.domain, self.order.period, hi=store.n,
                                distributed=self.domain.size > 1, threads=scene.run.threads)
        if scene.run.threads > 1:
            _start_threads(scene.run.threads)
        self.workstore = WorkStore(self.effects, self.domain, self.timers, self.order.period,
                              self.order.leaf_size)
        self.ctx.enter_halo = lambda radius, extra=(): self.workstore.enter(
            self.store, self.ctx, self.order.keys, radius, extra)
        self.ctx.essential_tree = lambda *a: self.workstore.essential_tree(self.order.decomp,
                                                                      self.ctx, *a)
        self.ctx.gather_all = self.workstore.gather_all
        self.ctx.with_ghosts = lambda values: self.workstore.with_ghosts(self.ctx, values)
        for e in self.effects:  # static options (kernel, viscosity terms) the time step reads too
            e.prepare(self.ctx)
        self.evaluator = Evaluator(scene, self.effects, self.ctx, self.workstore, self.timers)
        self.minima = NeighbourMinima(self.effects, self.ctx, self.workstore, self.timers)
        self.clock = Clock()
        # this rank's particle updates, force evaluations and (block steps) steps cut
        # short by the limiter, over the steps of this Simulation
        self.work = {"updates": 0, "evaluations": 0, "woken": 0}
        self.last_updates = 0
        self.restarted = False
        self.units = Units.from_scene(scene.units)
        self.stepping = Stepping(self)
        self.view = RunView(self)  # what output and diagnostics read of the run
        self.output = RunOutput(self.view, out_dir, quiet=quiet, overwrite=overwrite)

    # ---- the parts, composed ------------------------------------------------
    def sort_and_build(self) -> None:
        """Canonical order, this step's domains (migration) and the tree (collective)."""
        self.store = self.order.sort_and_build(self.store, self.ctx)
        self.workstore.leave(self.store, self.ctx)

    def evaluate(self, vel: np.ndarray, u: np.ndarray | None,
                 active: np.ndarray | None = None) -> None:
        """One force evaluation (see :meth:`Evaluator.evaluate`)."""
        self.evaluator.evaluate(self.store, self.order.keys, vel, u, active)

    def particle_timesteps(self) -> dict[str, np.ndarray]:
        """Each criterion's largest stable step for every own particle."""
        return self.evaluator.particle_timesteps(self.store, self.domain.owned)

    def timestep(self) -> float:
        """The global step: the smallest criterion, dt_max and the integrator's hint."""
        ip = self.scene.integrator
        dts = [float(v.min(initial=math.inf)) for v in self.particle_timesteps().values()]
        dt = self.domain.min(min(dts, default=math.inf))
        if ip.dt_max > 0:
            dt = min(dt, ip.dt_max)
        if self.clock.dt_next > 0:
            dt = min(dt, self.clock.dt_next)
        return dt

    def check_dt(self, dt: float) -> None:
        health.check_dt(dt, self.scene.integrator.dt_min, self.output)

    def check_finite(self) -> None:
        health.check_finite(self.store, self.domain, self.output)

    def pipeline(self) -> dict:
        """The assembled pipeline, for ``parsph info`` and the run log."""
        return pipeline(self.scene, self.effects, self.integrator, self.fields,
                        self.workstore, self.output.datasets())

    # ---- the run --------------------------------------------------------
    def initialise(self) -> float:
        """Sort, evaluate forces at t = 0 and write the first outputs; returns wall time."""
        t0 = time.perf_counter()
        self.sort_and_build()
        self.evaluate(self.store["vel"], self.store["u"] if self.scene.energy_equation else None)
        wall = time.perf_counter() - t0
        for e in self.effects:
            e.start(self.ctx)
        self.output.start(first_eval_seconds=wall)
        # non-finite initial conditions stop here: a first step would drift them into
        # the neighbour search, which never settles on NaN positions
        self.check_finite()
        return wall

    def step(self) -> float:
        """One accepted step (Heun may retry), or one cycle of block steps; returns dt."""
        self.timers.start_step()
        clock, it = self.clock, self.integrator
        t_end = self.scene.run.t_end
        if clock.t >= t_end * (1 - 1e-12):  # a step of 0 would read as a collapsed step
            raise RunError(f"the run is at t = {clock.t:.6g}, its run.t_end = {t_end:.6g}: "
                           "no step is left (raise run.t_end to go on)")
        t_stop = self.output.next_stop(clock.t)
        if it.block:
            dt = it.cycle(self.stepping, t_stop - clock.t)
            done = (it.updates, it.substeps, it.woken)
        else:
            dt = self._global_step(t_stop)
            done = (self.store.n * it.evaluations_per_step, it.evaluations_per_step, 0)
        for key, v in zip(("updates", "evaluations", "woken"), done):
            self.work[key] += v
        self.last_updates = done[0]
        self._book_exchanges()
        clock.t = clock.t + dt if t_stop - clock.t - dt > 1e-12 * max(abs(t_stop), 1.0) \
            else t_stop
        clock.step_count += 1
        clock.dt_history.append(dt)
        if not it.block:  # a cycle calls them after each substep
            for e in self.effects:
                with self.timers(e.timer):
                    e.after_step(self.ctx, dt)
        self.check_finite()
        return dt

    def _global_step(self, t_stop: float) -> float:
        """Steps of the integrator until one is accepted; returns its dt."""
        while True:
            dt = min(self.timestep(), t_stop - self.clock.t)
            self.check_dt(dt)
            self.sort_and_build()
            accepted, suggestion = self.integrator.step(self.stepping, dt)
            self.clock.dt_next = suggestion
            if accepted:
                return dt

    def _book_exchanges(self) -> None:
        dom = self.domain
        dom.exchange_counts["migrated"] = self.order.decomp.migrated
        for k, v in dom.exchange_counts.items():
            dom.exchange_totals[k] = dom.exchange_totals.get(k, 0) + v

    # ---- checkpoints -----------------------------------------------------
    def checkpoint_state(self) -> dict:
        """The run state, the same on every rank (collective)."""
        return restart.checkpoint_state(self.clock, self.effects, self.domain,
                                        self.output.state())

    @classmethod
    def from_checkpoint(cls, path, comm=None, out_dir=None, sets=None,
                        quiet: bool = False) -> "Simulation":
        """A simulation continuing from a checkpoint, on any number of ranks."""
        return restart.restore(cls, path, comm=comm, out_dir=out_dir, sets=sets, quiet=quiet)

    # ---- the run --------------------------------------------------------
    def run(self) -> RunResult:
        """Initialise (unless restarted) and advance to t_end, max_steps or a signal."""
        wall0 = time.perf_counter()
        if not self.restarted:
            self.initialise()
        else:
            self.output.start(first_eval_seconds=0.0)
        caught: list[int] = []
        # from the first step on, a stop signal stops the run at a checkpoint; one that
        # comes after the last step (while the final snapshot is written) is noted only
        with noting_stop_signals(caught):
            try:
                n_updates, stopped = self._advance(caught)
            except BaseException as exc:
                self.output.close(final_snapshot=False)  # no collectives: a rank may have failed
                if isinstance(exc, KeyboardInterrupt):  # Ctrl-C: say so to a job chain
                    self.output.write_status("interrupted", None)
                raise
            self.output.close()
        if caught and stopped == "end":
            self.output.log("parsph: a stop signal came after the last step: the run ended "
                            "normally")
        wall = time.perf_counter() - wall0
        steps_s = self.output.step_seconds
        # every rank's updates: the run's rate, not rank 0's share of it
        rate = self.domain.sum(n_updates) / steps_s if steps_s > 0 else math.nan
        self.output.summary(wall, rate)
        return RunResult(self.clock.step_count, self.clock.t, wall, rate,
                         list(self.clock.dt_history), stopped)

    def more_steps(self) -> bool:
        """Whether run.t_end and run.max_steps leave a step to run."""
        rp, clock = self.scene.run, self.clock
        return clock.t < rp.t_end * (1 - 1e-12) and not (rp.max_steps and
                                                         clock.step_count >= rp.max_steps)

    def _dense_enough(self) -> bool:
        """Whether the peak density has reached run.stop_density (collective)."""
        limit = self.scene.run.stop_density
        if limit <= 0.0:
            return False
        peak = self.domain.max(float(self.store["rho"][:self.store.n].max(initial=0.0)))
        if peak < limit:
            return False
        self.output.log(f"parsph: peak density {peak:.6g} reached run.stop_density = "
                        f"{limit:.6g} at step {self.clock.step_count}, t = {self.clock.t:.6g}")
        return True

    def advance(self) -> tuple[int, str]:
        """The step loop; returns (particle updates, why it stopped)."""
        with noting_stop_signals([]) as caught:
            return self._advance(caught)

    def _advance(self, caught: list) -> tuple[int, str]:
        """The step loop, stopping at a checkpoint once ``caught`` holds a signal."""
        n_updates = 0
        while self.more_steps():
            step_t0 = time.perf_counter()
            self.step()
            n_updates += self.last_updates
            self.output.after_step(time.perf_counter() - step_t0)
            if self.domain.any(bool(caught)):
                self._stop_on_signal()
                return n_updates, "signal"
            if self.output.checkpoint_due():
                self.output.checkpoint()
            if self._dense_enough():
                break
        self.output.write_status("end", None)
        return n_updates, "end"

    def _stop_on_signal(self) -> None:
        path = self.output.checkpoint()
        self.output.log(f"parsph: signal received: checkpoint {path} written at step "
                        f"{self.clock.step_count}, t = {self.clock.t:.6g}; continue with "
                        f"'parsph run --restart {path}'")
        self.output.write_status("signal", path)
