"""Checkpoint state in and out: what a run must keep besides its particle
fields (the clock, the output cadence, the effects' running totals), and a
run rebuilt from a checkpoint on any number of ranks."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from parsph.errors import RunError, SceneError
from parsph.io.run_folder import check_fresh
from parsph.parallel import Domain
from parsph.particles import ParticleStore

#: tables a restart's --set may not change: the particles come from the checkpoint
FIXED_AT_RESTART = ("initial", "domain", "units")
#: fields of a block-step run that a checkpoint of a global-step run lacks
BLOCK_STATE = {"tick_begin", "tick_end", "divv", "curlv", "wgrav", "rho_drift", "h_drift",
               "omega_drift", "zeta_drift"}


def checkpoint_state(clock, effects, domain: Domain, output_state: dict) -> dict:
    """The run state, the same on every rank (collective: effect shares are summed)."""
    totals = {e.name: {k: float(domain.sum(float(v))) for k, v in e.state().items()}
              for e in effects}
    return {"t": clock.t, "step_count": clock.step_count, "dt_next": clock.dt_next,
            "dt_history": clock.dt_history, "output": domain.bcast(output_state),
            "effects": totals}


def restore(cls, path, comm=None, out_dir=None, sets=None, quiet: bool = False):
    """A simulation of class ``cls`` continuing from a checkpoint, on any number of ranks."""
    from parsph.io.checkpoint import read_checkpoint
    from parsph.scene import apply_overrides, build_scene

    fixed = [item for item in sets or [] if item.split("=", 1)[0].split(".")[0].strip()
             in FIXED_AT_RESTART]
    if fixed:
        raise SceneError(f"--set {fixed[0]!r}: [initial], [domain] and [units] cannot change "
                         "at a restart (the particles, their box and the meaning of their "
                         "numbers come from the checkpoint)")
    home = Path(path).resolve().parent
    if out_dir is not None and Path(out_dir).resolve() != home:
        try:
            check_fresh(Path(out_dir))
        except RunError:  # another run's folder: the two runs would mix
            raise RunError(f"'{out_dir}' already holds another run: a restart continues in "
                           f"its checkpoint's folder ({home}) or in a new one") from None
    dom = Domain(comm)
    # collective: an unreadable or damaged file ends every rank with the same line
    # (rank r reads slab r, so damage may show on some ranks only)
    source, state, fields = read_checkpoint(path, domain=dom)
    scene = build_scene(apply_overrides(source, sets or []))
    n = fields["pos"].shape[0]
    fields.setdefault("cost", np.ones(n, np.int64))  # load-balance weights: any will do
    names = list(fields)
    store = ParticleStore(n, names)
    for k, v in fields.items():
        store[k] = v
    sim = cls(scene, comm=comm, out_dir=out_dir if out_dir is not None else Path(path).parent,
              quiet=quiet, store=store, overwrite=True, store_is_share=True)
    sim.store.keep_only(sim.fields)
    missing = set(sim.fields) - set(names)
    if scene.integrator.block_levels > 0:  # switching to block steps at a restart
        missing -= start_block_state(sim.store, missing)
    if missing:
        raise RunError(f"checkpoint '{path}' lacks the fields {sorted(missing)} that the "
                       "(overridden) scene needs")
    clock = sim.clock
    clock.t, clock.step_count, clock.dt_next = state["t"], state["step_count"], state["dt_next"]
    clock.dt_history = list(state["dt_history"])
    for e in sim.effects:
        totals = state["effects"].get(e.name, {})
        e.set_state({k: v if sim.domain.is_root else 0.0 for k, v in totals.items()})
    sim.output.set_state(state["output"], restart_from=Path(path))
    sim.ctx.evaluated = True
    sim.restarted = True
    return sim


def start_block_state(store: ParticleStore, missing: set) -> set:
    """The block-step fields a checkpoint of a global-step run lacks: the step
    ticks (set at every cycle start), div v (0 until the first evaluation), the
    drift rates' offsets (0: the continuity equation until a step has measured
    them) and the gravitational work m v . a_grav. Returns the names it added."""
    added = missing & BLOCK_STATE
    for name in added:
        store.add(name)
    if "wgrav" in added:
        store["wgrav"] = store["mass"] * np.einsum("ij,ij->i", store["vel"], store["agrav"])
    return added
