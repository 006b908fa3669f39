"""Relaxing a polytrope before t = 0 (see :mod:`parsph.ics.relax` for why):
the relaxation scene evolved on the job's ranks with every velocity damped,
v <- v exp(-dt / t_damp), after each step, then one more force evaluation
for the SPH densities of the final positions. Rank 0 stores the star."""
from __future__ import annotations

import math

import numpy as np

from parsph.ics.relax import RelaxedStarRequest, write_relaxed
from parsph.parallel import Domain
from parsph.prepare.collective import Progress, by_id, say, scratch_folder, store_once


#: most steps whose energy terms travel to rank 0 together (one collective per batch)
HISTORY_BATCH = 32
#: and at most this many float64 terms in a batch (the memory it takes on rank 0)
HISTORY_TERMS = 4_000_000


def virial_ratio(ke_terms: np.ndarray, pe_terms: np.ndarray | None) -> float:
    """Kinetic energy over |potential energy| from the per-particle m v^2 and
    m phi in the canonical order: how far from rest the star is."""
    ke = 0.5 * float(np.sum(ke_terms))
    pe = 0.5 * float(np.sum(pe_terms)) if pe_terms is not None else 0.0
    return ke / abs(pe) if pe else ke


class VirialHistory:
    """(t, E_kin/|E_grav|) after each step on rank 0. Each rank keeps its rows'
    energy terms of a batch of steps; rank 0 gathers them, concatenates them in
    rank order (the canonical order, so the sums have the same bits on any rank
    count) and sums: one collective per batch, not per step."""

    def __init__(self, domain: Domain, n_total: int) -> None:
        self.domain = domain
        self.batch = max(1, min(HISTORY_BATCH, HISTORY_TERMS // max(1, 2 * n_total)))
        self.pending: list[tuple[float, np.ndarray, np.ndarray | None]] = []
        self.rows: list[tuple[float, float]] = []

    def add(self, t: float, store) -> None:
        pe = store["mass"] * store["phi"] if "phi" in store else None
        self.pending.append((t, store["mass"] * np.sum(store["vel"] ** 2, axis=1), pe))
        if len(self.pending) >= self.batch:
            self.flush()

    def flush(self) -> None:
        parts = self.domain.gather(self.pending)
        if parts is not None:
            for k, (t, _, pe) in enumerate(self.pending):
                ke_terms = np.concatenate([p[k][1] for p in parts])
                pe_terms = None if pe is None else np.concatenate([p[k][2] for p in parts])
                self.rows.append((t, virial_ratio(ke_terms, pe_terms)))
        self.pending = []

    def latest(self) -> str:
        return f"E_kin/|E_grav| {self.rows[-1][1]:.2e}" if self.rows else "E_kin/|E_grav| -"


def run_relaxation(raw: dict, t_damp: float, comm=None) -> dict | None:
    """Evolve the relaxation scene with damped velocities, collectively over
    ``comm``; on rank 0 (None elsewhere) the positions and SPH densities in
    particle-ID order, the history of E_kin/|E_grav|, the step count and the
    seconds of the step loop (without the set-up and first evaluation, which
    may compile kernels)."""
    from parsph.engine import Simulation
    from parsph.scene import build_scene

    domain = Domain(comm)  # its own: the run's exchange accounting stays the run's
    with scratch_folder(domain) as tmp:
        sim = Simulation(build_scene(raw), comm=comm, out_dir=tmp, quiet=True)
        sim.initialise()
        t_end = raw["run"]["t_end"]
        history = VirialHistory(domain, sim.domain.n_total())
        history.add(0.0, sim.store)
        progress = Progress(domain)
        while sim.t < t_end * (1.0 - 1e-12):
            dt = sim.step()
            sim.store["vel"] *= math.exp(-dt / t_damp)
            history.add(sim.t, sim.store)
            progress.tick(lambda: f"t = {sim.t:.4g} of {t_end:.4g}, {sim.step_count} steps, "
                                  f"{history.latest()}")
        history.flush()
        loop_seconds = progress.elapsed
        # one more force evaluation: the densities of the final positions
        sim.sort_and_build()
        sim.evaluate(sim.store["vel"], None)
        out = by_id(sim, ("pos", "rho"))
    if out is None:
        return None
    return dict(out, history=np.array(history.rows), steps=sim.step_count,
                loop_seconds=loop_seconds)


def make_star(req: RelaxedStarRequest, comm=None) -> None:
    """Relax the requested star on the ranks of ``comm`` and store it once."""
    domain = Domain(comm)
    say(domain, f"relaxing {req.describe()} on {domain.size} rank(s); stored in "
                f"{req.path.parent} for the next runs ...")
    progress = Progress(domain)
    out = run_relaxation(req.raw, req.t_damp, comm=comm)
    store_once(domain, req.path, lambda: write_relaxed(req, out))
    if out is not None:
        hist = out["history"]
        say(domain, f"relaxed in {progress.elapsed:.1f} s ({out['loop_seconds']:.1f} s in "
                    f"{out['steps']} steps): "
                    f"E_kin/|E_grav| {hist[:, 1].max():.2e} at most, {hist[-1, 1]:.2e} at the end")
