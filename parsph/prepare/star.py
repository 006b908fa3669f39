"""Stars before t = 0. Relaxing one (see :mod:`parsph.ics.relax` for why):
the relaxation scene evolved on the job's ranks with every velocity damped,
v <- v exp(-dt / t_damp), after each step, then one more force evaluation
for the SPH densities of the final positions. Solving the hydrostatic model
of a star whose EOS is not an ideal gas or a polytrope
(:mod:`parsph.ics.star_model`) with the run's own EOS effect. Rank 0 stores
either."""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from parsph.analysis.hydrostatic import StarModel
from parsph.errors import SceneError
from parsph.ics.relax import RelaxedStarRequest, write_relaxed
from parsph.ics.star_model import ISENTROPIC_KINDS, StarModelRequest, write_model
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
        sim.evaluate(sim.store["vel"], sim.store["u"] if "u" in sim.store else None)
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


def eos_functions(scene) -> tuple[Callable, Callable | None]:
    """``pressure(rho, u) -> (P, c)`` as the run's EOS effect computes them (its own
    pressure stage on a store of these states: the EOS of the model is the run's,
    whatever its tables), and ``temperature(rho, u) -> T`` in K for the h2_he gas
    (None for the others)."""
    from parsph.engine.context import ForceContext
    from parsph.particles import ParticleStore
    from parsph.physics.eos import EquationOfState
    from parsph.physics.h2_he import temperature_h2_he

    effect, contexts = EquationOfState(scene), {}

    def pressure(rho, u):
        n = np.size(rho)
        if n not in contexts:  # one store per size: the ODEs call it with one state at a time
            arrays = {k: np.zeros(n) for k in ("rho", "u", "P", "cs", "prho2")}
            store = ParticleStore.from_arrays(dict(arrays, id=np.arange(n, dtype=np.int64)))
            contexts[n] = ForceContext(store=store, domain=None, period=None, lo=0, hi=n,
                                       u=store["u"])
        ctx = contexts[n]
        ctx.store["rho"] = rho
        ctx.store["u"] = u
        effect.pressure(ctx)
        return ctx.store["P"].copy(), ctx.store["cs"].copy()

    if scene.eos.kind != "h2_he":
        return pressure, None
    return pressure, lambda rho, u: temperature_h2_he(
        rho, u, effect.lookup, u_to_cgs=effect.u_to_cgs, rho_to_cgs=effect.rho_to_cgs)[0]


def solve_model(req: StarModelRequest) -> tuple[StarModel, np.ndarray | None]:
    """The model and its temperature profile (None for a barotrope); a SceneError
    if there is none."""
    from parsph.analysis.hydrostatic import NoModel
    from parsph.analysis.star_shooting import bounded_star, isentropic_star, star_at_temperature
    from parsph.scene import build_scene

    pressure, temperature = eos_functions(build_scene(req.raw))
    try:
        if req.raw["eos"]["kind"] not in ISENTROPIC_KINDS:
            model = bounded_star(pressure, req.mass, req.radius, req.G)
        elif req.radius > 0.0:
            model = isentropic_star(pressure, req.mass, req.radius, req.G)
        else:
            model = star_at_temperature(pressure, temperature, req.mass,
                                        req.central_temperature, req.G)
    except NoModel as exc:
        size = "radius" if req.radius > 0.0 else "central_temperature"
        raise SceneError(f"{exc}: change initial.mass or initial.{size} (or the [eos])") from None
    T = temperature(model.rho, model.u) if temperature is not None else None
    return model, T


def make_model(req: StarModelRequest, comm=None) -> None:
    """Solve the requested model on rank 0 and store it once (a model that cannot
    be made is the same SceneError on every rank)."""
    domain = Domain(comm)
    say(domain, f"solving {req.describe()}; stored in {req.path.parent} for the next runs ...")
    progress = Progress(domain)
    result = error = None
    if domain.is_root:
        try:
            result = solve_model(req)
        except SceneError as exc:
            error = str(exc)
    error = domain.bcast(error)
    if error:
        raise SceneError(error)
    store_once(domain, req.path, lambda: write_model(req, *result))
    if result is not None:
        model, T = result
        hot = f", central temperature {T[0]:.5g} K" if T is not None else ""
        say(domain, f"solved in {progress.elapsed:.1f} s: radius {model.radius:.6g}, central "
                    f"density {model.rho_c:.6g}{hot}")
