"""``parsph bench``: particle updates per second on standard cases.

hydro_box: 3D periodic box, 40^3 = 64,000 particles (perturbed lattice with
small random velocities), N_N = 50, M4 kernel, Monaghan-Gingold viscosity, all
particles active, one step = h + neighbours + density + force + KDK.
Compilation is excluded (one untimed warm-up step) and reported separately.
"""
from __future__ import annotations

import json
import platform
import tempfile
import time

CASES = {
    "hydro_box": ("box", []),
    "sedov": ("sedov", []),
}


def run_bench(case: str, n: int, steps: int, json_path: str | None, comm) -> dict:
    from parsph.engine import Simulation
    from parsph.errors import SceneError
    from parsph.scene import load_scene

    if case not in CASES:
        raise SceneError(f"unknown bench case '{case}': one of {', '.join(CASES)}")
    name, sets = CASES[case]
    sets = sets + [f"initial.n={n}", "run.snapshots=false", "run.t_end=1e9",
                   f"run.max_steps={steps + 1}"]
    scene = load_scene(name, sets)
    with tempfile.TemporaryDirectory() as tmp:
        sim = Simulation(scene, comm=comm, out_dir=tmp, quiet=True)
        t0 = time.perf_counter()
        sim.initialise()
        sim.step()  # compiles whatever the first evaluation did not
        compile_s = time.perf_counter() - t0
        sim.timers = type(sim.timers)()
        t1 = time.perf_counter()
        for _ in range(steps):
            sim.step()
        wall = time.perf_counter() - t1
        sim.output.close()
    nranks = sim.domain.size
    rate = sim.store.n * steps / wall
    result = {
        "case": case, "particles": sim.store.n, "ranks": nranks, "steps": steps,
        "n_neigh": scene.n_neigh, "seconds_per_step": wall / steps,
        "updates_per_second": rate, "updates_per_second_per_rank": rate / nranks,
        "first_step_seconds_incl_compile": compile_s,
        "phases_seconds_per_step": {k: v / steps for k, v in sim.timers.total.items() if v > 0},
        "machine": platform.processor() or platform.machine(),
    }
    if sim.domain.is_root:
        print(f"bench {case}: {sim.store.n} particles, {nranks} rank(s), N_N = {scene.n_neigh}, "
              f"{steps} steps")
        print(f"  {rate:,.0f} particle updates/s ({wall / steps * 1e3:.1f} ms/step); "
              f"first step incl. compile {compile_s:.1f} s")
        for k, v in sorted(result["phases_seconds_per_step"].items(), key=lambda kv: -kv[1]):
            print(f"  {k:<12}{v * 1e3:9.2f} ms/step")
        if json_path:
            with open(json_path, "w") as f:
                json.dump(result, f, indent=2)
    return result
