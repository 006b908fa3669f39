"""Relaxing a polytrope before t = 0 (see :mod:`parsph.ics.relax` for why):
the relaxation scene evolved on the job's ranks with every velocity damped,
v <- v exp(-dt / t_damp), after each step, then one more force evaluation
for the SPH densities of the final positions. Rank 0 stores the star."""
from __future__ import annotations

import math

import numpy as np

from parsph.ics.relax import RelaxedStarRequest, write_relaxed
from parsph.parallel import Domain
from parsph.prepare.collective import Progress, by_id, canonical, say, scratch_folder, store_once


def virial_ratio(domain: Domain, store) -> float:
    """Kinetic energy over |potential energy|: how far from rest the star is
    (sums over the canonical order: the same bits on every rank count)."""
    ke = 0.5 * float(np.sum(canonical(domain, store["mass"] * np.sum(store["vel"] ** 2, axis=1))))
    pe = 0.5 * float(np.sum(canonical(domain, store["mass"] * store["phi"]))) \
        if "phi" in store else 0.0
    return ke / abs(pe) if pe else ke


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
        history = [(0.0, virial_ratio(domain, sim.store))]
        progress = Progress(domain)
        while sim.t < t_end * (1.0 - 1e-12):
            dt = sim.step()
            sim.store["vel"] *= math.exp(-dt / t_damp)
            history.append((sim.t, virial_ratio(domain, sim.store)))
            progress.tick(lambda: f"t = {sim.t:.4g} of {t_end:.4g}, {sim.step_count} steps, "
                                  f"E_kin/|E_grav| {history[-1][1]:.2e}")
        loop_seconds = progress.elapsed
        # one more force evaluation: the densities of the final positions
        sim.sort_and_build()
        sim.evaluate(sim.store["vel"], None)
        out = by_id(sim, ("pos", "rho"))
    if out is None:
        return None
    return dict(out, history=np.array(history), steps=sim.step_count, loop_seconds=loop_seconds)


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
