"""``parsph bench SCENE --block LEVELS``: one scene to its end with one global step
and with block time steps: wall time, force evaluations, particle updates and
energy error of each."""
from __future__ import annotations

import tempfile

from parsph import measure
from parsph.bench.machine import machine_rates, scored
from parsph.bench.record import energy_key, timed_energy, write_json


def _run_to_end(scene, comm) -> dict:
    """Wall time of one run from t = 0 to the scene's t_end (the first evaluation and
    its compile excluded), its particle updates and its energy error."""
    from parsph.prepare import simulation

    with tempfile.TemporaryDirectory() as tmp:
        sim = simulation(scene, comm=comm, out_dir=comm.bcast(tmp, root=0), quiet=True)
        sim.initialise()
        wall, energy = timed_energy(sim, sim.advance)
        sim.output.close(final_snapshot=False)
    dom, work = sim.domain, sim.work
    return {"wall_seconds": wall, "steps": sim.step_count,
            "force_evaluations": work["evaluations"],
            "particle_updates": measure.particle_updates(sim),
            "woken": int(dom.sum(work["woken"])),
            "energy_error": energy,
            "phases_seconds": {k: v for k, v in sim.timers.total.items() if v > 0}}


def block_bench(scene_name: str, levels: int, t_end: float | None, json_path: str | None, comm,
                sets: list[str] | None = None) -> dict:
    """The same scene to the same t_end with one global step and with block time steps
    of ``levels`` levels: wall time, force evaluations, particle updates, energy error."""
    from parsph.scene import load_scene

    base = (sets or []) + ["run.snapshots=false", "run.output_every=0"] + \
        ([f"run.t_end={t_end}"] if t_end else [])
    def scene(lv: int, extra: tuple[str, ...] = ()):
        return load_scene(scene_name, base + list(extra) + [f"integrator.block_levels={lv}"])

    # one step of each compiles their kernels, with the searches for a subset of rows,
    # which that step may not reach (parsph.tree.kept_pairs)
    from parsph.tree.kept_pairs import warm_kernels

    measure.warm(lambda: (warm_kernels(), _run_to_end(scene(levels, ("run.max_steps=1",)), comm),
                          _run_to_end(scene(0, ("run.max_steps=1",)), comm)))
    before = machine_rates()
    g, b = _run_to_end(scene(0), comm), _run_to_end(scene(levels), comm)
    machine = scored(before, machine_rates())
    key = energy_key(scene(0))
    result = {"case": "block", "scene": scene_name, "levels": levels, "sets": base,
              "energy": key, "machine_score": machine,
              "ranks": comm.Get_size(), "global": g, "block": b,
              "speedup": g["wall_seconds"] / b["wall_seconds"],
              "update_ratio": g["particle_updates"] / b["particle_updates"],
              "energy_error_ratio": b["energy_error"] / max(g["energy_error"], 1e-300)}
    if comm.Get_rank() == 0:
        print(f"bench block: {scene_name} to t = {load_scene(scene_name, base).run.t_end:g}, "
              f"{levels} levels, {comm.Get_size()} rank(s), energy error of {key}")
        for label, r in (("global", g), ("block", b)):
            print(f"  {label:<7}{r['wall_seconds']:9.2f} s  {r['steps']:6d} steps "
                  f"{r['force_evaluations']:6d} evaluations {r['particle_updates']:12,d} updates"
                  f"  energy error {r['energy_error']:.2e}" +
                  (f"  woken {r['woken']:,}" if label == "block" else ""))
        print(f"  block steps: {result['speedup']:.2f}x faster, {result['update_ratio']:.2f}x "
              f"fewer updates, energy error x {result['energy_error_ratio']:.2f}")
        print(f"  machine score {machine['score']:.2f} (fixed loops before and after; "
              "1.0 = reference)")
        write_json(json_path, result)
    return result
