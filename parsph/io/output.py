"""The run folder and the run log: snapshots on a cadence, diagnostics.csv and
timing.csv (a row per step), step lines, a progress bar, the closing summary."""
from __future__ import annotations

import csv
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from parsph.errors import RunError
from parsph.io.checkpoint import checkpoint_name, prune_checkpoints, write_checkpoint
from parsph.io.diagnostics import columns, conserved
from parsph.io.run_folder import check_fresh, clear_run, trim_logs
from parsph.io.snapshot import snapshot_fields, write_snapshot
from parsph.timers import PHASES


class RunOutput:
    """The outputs of one run; ``run`` is its read-only face
    (:class:`parsph.engine.views.RunView`)."""

    def __init__(self, run, out_dir, quiet: bool = False, overwrite: bool = True) -> None:
        self.run = run
        self.root = run.domain.is_root
        self.quiet = quiet or not self.root
        self.dir = Path(out_dir) if out_dir is not None else Path("runs") / run.scene.run.name
        if not overwrite:
            check_fresh(self.dir)
        self.snap_index = 0
        self.next_time = 0.0
        self.last_snap_step = -1
        self._files = []
        self._bar = None
        self.step_seconds = 0.0
        self.restart_from = None
        self.last_checkpoint_wall = time.monotonic()

    # ---- helpers --------------------------------------------------------
    def log(self, text: str) -> None:
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.write(text)
        else:
            print(text, flush=True)

    def datasets(self) -> list[str]:
        return [ds for _, ds in snapshot_fields(self.run.fields)]

    def _open_csv(self, name: str, header) -> csv.writer:
        """A CSV log with a header row; on a restart, appended to without one."""
        append = self.restart_from is not None and (self.dir / name).exists()
        f = open(self.dir / name, "a" if append else "w", newline="")
        self._files.append(f)
        w = csv.writer(f)
        if not append:
            w.writerow(header)
        return w

    # ---- restart state --------------------------------------------------
    def state(self) -> dict:
        return {"snap_index": self.snap_index, "next_time": self.next_time,
                "last_snap_step": self.last_snap_step, "step_seconds": self.step_seconds}

    def set_state(self, state: dict, restart_from) -> None:
        self.snap_index = state["snap_index"]
        self.next_time = state["next_time"]
        self.last_snap_step = state["last_snap_step"]
        self.step_seconds = state["step_seconds"]
        self.restart_from = restart_from

    # ---- lifecycle --------------------------------------------------------
    def start(self, first_eval_seconds: float) -> None:
        run = self.run
        problem = None
        if self.root:
            try:
                self.dir.mkdir(parents=True, exist_ok=True)
                if self.restart_from is None:
                    clear_run(self.dir)  # none of an earlier run's files may stay beside these
                else:
                    trim_logs(self.dir, run.step_count)
                (self.dir / "scene.json").write_text(_json(run.scene.source))
                self.columns = columns(run)
                self.diag = self._open_csv("diagnostics.csv", self.columns)
                self.timing = self._open_csv("timing.csv", ("step", "t", "dt", "step_s") + PHASES)
            except RunError as exc:  # an earlier run's file that cannot be removed
                problem = str(exc)
            except OSError as exc:
                problem = f"cannot create the output folder '{self.dir}': {exc.strerror}"
        # every rank learns whether the folder exists, and they stop together if not
        problem = run.domain.bcast(problem)
        if problem:
            raise RunError(problem)
        p = run.pipeline()
        n_total = int(run.domain.sum(run.store.n))  # collective: every rank is here
        self.log(f"parsph: scene '{run.scene.run.name}', {n_total} particles, "
                 f"{run.domain.size} rank(s), dim {run.scene.domain.dim}, output in {self.dir}")
        self.log("  effects: " + ", ".join(p["effects"]) + f"; integrator {p['integrator']}")
        rp = run.scene.run
        if self.restart_from is not None:
            self.log(f"  restarted from {self.restart_from} at step {run.step_count}, "
                     f"t = {run.t:.6g}")
            self.last = conserved(run)
        else:
            self.log(f"  first force evaluation {first_eval_seconds:.2f} s "
                     "(includes numba compilation unless cached)")
            self.next_time = rp.output_every if rp.output_every > 0 else rp.t_end
            self._diagnostics_row(0.0)
            if rp.snapshots:
                self._snapshot()
        if not self.quiet:
            from tqdm import tqdm

            self._bar = tqdm(total=rp.t_end, unit="t", delay=3.0, disable=_bar_off(),
                             file=sys.stderr,
                             bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}]")

    def next_stop(self, t: float) -> float:
        return min(self.run.scene.run.t_end, self.next_time) if self.next_time > t else \
            self.run.scene.run.t_end

    def after_step(self, step_seconds: float) -> None:
        run, rp = self.run, self.run.scene.run
        self.step_seconds += step_seconds
        with run.timers("diagnostics"):
            self._diagnostics_row(run.dt_history[-1])
        if self.root:
            st = run.timers.step
            self.timing.writerow([run.step_count, f"{run.t:.10g}", f"{run.dt_history[-1]:.6g}",
                                  f"{step_seconds:.6f}"] + [f"{st.get(p, 0.0):.6f}" for p in PHASES])
        if run.step_count % rp.log_every == 0:
            st = run.timers.step
            top = sorted(((v, k) for k, v in st.items() if v > 0), reverse=True)[:4]
            phases = " ".join(f"{k} {100 * v / max(step_seconds, 1e-12):.0f}%" for v, k in top)
            it, block = run.integrator, ""
            if it.block:  # a step is a cycle
                active = it.updates / max(run.store.n * it.substeps, 1)
                block = f"  | {it.substeps} substeps, {active:.0%} active, {it.woken} woken"
            self.log(f"step {run.step_count:6d}  t {run.t:.6g}  dt {run.dt_history[-1]:.3e}  "
                     f"{step_seconds * 1e3:8.1f} ms  | {phases}{block}")
        if self._bar is not None:
            self._bar.update(run.t - self._bar.n)
        hit_time = run.t >= self.next_time * (1 - 1e-12) and self.next_time <= rp.t_end
        hit_step = rp.output_every_steps and run.step_count % rp.output_every_steps == 0
        if hit_time:
            while self.next_time <= run.t * (1 + 1e-12):
                self.next_time = self.next_time + rp.output_every if rp.output_every > 0 \
                    else math.inf
        if rp.snapshots and (hit_time or hit_step):
            self._snapshot()

    def close(self, final_snapshot: bool = True) -> None:
        """Close the logs; after a normal end also write the final snapshot (collective)."""
        run = self.run
        if final_snapshot and run.scene.run.snapshots and self.last_snap_step != run.step_count:
            self._snapshot()
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        for f in self._files:
            f.close()
        self._files = []

    def write_status(self, stopped: str, checkpoint: Path | None) -> None:
        """run_status.json: why the run stopped, for job scripts that chain restarts."""
        run = self.run
        if not self.root:
            return
        status = {"stopped": stopped, "t": run.t, "t_end": run.scene.run.t_end,
                  "step": run.step_count, "checkpoint": str(checkpoint) if checkpoint else None}
        tmp = self.dir / ".run_status.json.tmp"
        tmp.write_text(_json(status))
        tmp.replace(self.dir / "run_status.json")

    def summary(self, wall: float, rate: float) -> None:
        run = self.run
        steps = max(run.step_count, 1)
        self.log(f"done: {run.step_count} steps to t = {run.t:.6g} in {wall:.2f} s; "
                 f"{rate:,.0f} particle updates/s (steps only)")
        self.log(f"  {'phase':<12}{'total s':>10}{'share':>8}{'ms/step':>10}")
        for phase, tot, share in run.timers.summary_rows(wall):
            self.log(f"  {phase:<12}{tot:>10.3f}{share:>7.1f}%{1e3 * tot / steps:>10.2f}")
        self._rank_accounting(steps)

    def _rank_accounting(self, steps: int) -> None:
        """Per rank: particles, ghosts and imported tree nodes (means per step),
        cost (interactions of the last evaluation), exchange volume; collective."""
        run = self.run
        dom = run.domain
        tot = dom.exchange_totals
        rows = dom.allgather((dom.owned_count(), tot.get("ghosts", 0) / steps,
                              tot.get("imported nodes", 0) / steps,
                              int(run.store["cost"].sum()), dom.bytes_sent / steps,
                              dom.bytes_received / steps))
        if dom.size == 1:
            return
        self.log(f"  {'rank':<6}{'particles':>10}{'ghosts':>10}{'imp.nodes':>10}{'cost':>12}"
                 f"{'sent MB/step':>14}{'recv MB/step':>14}")
        for r, (n, ghosts, nodes, cost, sent, recv) in enumerate(rows):
            self.log(f"  {r:<6}{n:>10}{ghosts:>10.0f}{nodes:>10.0f}{cost:>12}"
                     f"{sent / 1e6:>14.3f}{recv / 1e6:>14.3f}")
        cost = np.array([row[3] for row in rows], dtype=float)
        if cost.mean() > 0:
            self.log(f"  load imbalance (max/mean of cost): {cost.max() / cost.mean():.3f}; "
                     f"{run.rebalances} rebalance(s), "
                     f"{tot.get('migrated', 0) / steps:.0f} particles migrated per step")

    # ---- outputs --------------------------------------------------------
    def _snapshot(self) -> None:
        run = self.run
        with run.timers("io"):
            path = self.dir / f"snap_{self.snap_index:04d}.h5"
            try:
                write_snapshot(path, run)
            except OSError as exc:
                raise RunError(f"writing snapshot {path} failed: {exc}") from None
            self.snap_index += 1
            self.last_snap_step = run.step_count

    def checkpoint_due(self) -> bool:
        """Step or wall-clock cadence of [checkpoint]; rank 0's clock decides for all."""
        cp, run = self.run.scene.checkpoint, self.run
        due = bool(cp.every_steps) and run.step_count % cp.every_steps == 0
        if cp.every_minutes > 0:
            late = self.root and time.monotonic() - self.last_checkpoint_wall >= 60 * cp.every_minutes
            due = run.domain.any(late) or due
        return due

    def checkpoint(self) -> Path:
        """Write a checkpoint now (collective) and keep the newest [checkpoint] keep."""
        run = self.run
        path = self.dir / checkpoint_name(run.step_count)
        for f in self._files:  # the logs hold every step the checkpoint covers
            f.flush()
        with run.timers("io"):
            try:
                write_checkpoint(path, run)
            except OSError as exc:
                raise RunError(f"writing checkpoint {path} failed ({exc}); the earlier "
                               "outputs are intact") from None
            if self.root:
                prune_checkpoints(self.dir, run.scene.checkpoint.keep)
        self.last_checkpoint_wall = time.monotonic()
        return path

    def diagnostic_snapshot(self, kind: str) -> Path | None:
        """A snapshot of the state that stopped the run; None if it cannot be written."""
        run = self.run
        path = self.dir / f"diagnostic_{kind}_step{run.step_count:08d}.h5"
        try:
            write_snapshot(path, run)
        except Exception:  # the diagnosis matters more than its snapshot
            return None
        return path

    def _diagnostics_row(self, dt: float) -> None:
        run = self.run
        c = conserved(run)
        self.last = c
        if self.root:
            row = {"step": run.step_count, "t": run.t, "dt": dt, "wall": self.step_seconds, **c}
            self.diag.writerow([f"{row[k]:.16g}" if isinstance(row[k], float) else row[k]
                                for k in self.columns])

    # ---- diagnoses ------------------------------------------------------
    def dt_collapse_message(self, dt: float, snap) -> str:
        run = self.run
        last = getattr(self, "last", {})  # none yet if the very first step collapses
        return (f"the time step collapsed to {dt:.3e} (floor integrator.dt_min = "
                f"{run.scene.integrator.dt_min:.3e}) at step {run.step_count}, t = {run.t:.6g}; "
                f"the smallest smoothing length is {last.get('h_min', 0):.3e} and the "
                f"largest density {last.get('rho_max', 0):.3e}. "
                + _snap_text(snap))

    def non_finite_message(self, bad, count: int, snap) -> str:
        run = self.run
        name, _, pid, pos, h = bad
        last = run.dt_history[-1] if run.dt_history else 0.0
        return (f"non-finite values in field '{name}' of {count} particle(s) after step "
                f"{run.step_count} (t = {run.t:.6g}, last dt {last:.3e}); the first is particle "
                f"ID {pid} at {_vec(pos)} with h = {h:.3e}. " + _snap_text(snap))


def _snap_text(snap) -> str:
    return (f"The state is in the diagnostic snapshot {snap}." if snap is not None
            else "A diagnostic snapshot could not be written.")


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in v) + ")"


def _json(obj) -> str:
    import json

    return json.dumps(obj, indent=2, sort_keys=True) + "\n"


def _bar_off() -> bool | None:
    """tqdm's ``disable``: PARSPH_PROGRESS=1 shows the bar anywhere (a notebook, the
    pipe of a job started by parsph.run), 0 never; unset, only on a terminal."""
    return {"1": False, "0": True}.get(os.environ.get("PARSPH_PROGRESS", ""))
