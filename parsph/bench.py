"""``parsph bench``: particle updates per second on standard cases.

hydro_box: 3D periodic box, 40^3 = 64,000 particles (perturbed lattice with
small random velocities), N_N = 50, M4 kernel, Monaghan-Gingold viscosity, all
particles active, one step = h + neighbours + density + force + KDK.
Compilation is excluded (one untimed warm-up step) and reported separately.
"""
from __future__ import annotations

import json
import platform

import numpy as np
import tempfile
import time

CASES = {
    "hydro_box": ("box", []),
    "sedov": ("sedov", []),
    "evrard": ("evrard", ["run.t_end=1e9"]),
}
#: lattice points per axis (hydro_box, sedov) or particles (evrard) when --n is not given
DEFAULT_N = {"hydro_box": 40, "sedov": 32, "evrard": 51000}


def force_error(sim, sample: int = 1000, seed: int = 1) -> float:
    """rms relative error of the gravitational accelerations of a random sample
    of particles against direct summation."""
    from parsph.physics.gravity import SOFTENING_CODES, direct_gravity

    s, g = sim.store, sim.scene.gravity
    idx = np.sort(np.random.default_rng(seed).choice(s.n, min(sample, s.n), replace=False))
    a = np.zeros((idx.size, 3))
    phi = np.zeros(idx.size)
    hg = next(e for e in sim.effects if e.table == "gravity").grav_h(sim.ctx)
    direct_gravity(s["pos"], s["mass"], hg, idx, SOFTENING_CODES[g.softening], g.epsilon, g.G,
                   a, phi)
    err = np.linalg.norm(s["agrav"][idx] - a, axis=1) / np.linalg.norm(a, axis=1)
    return float(np.sqrt(np.mean(err**2)))


def snapshot_bench(n_side: int, comm, json_path: str | None) -> dict:
    """Throughput of the collective snapshot writer against one process writing the
    same arrays with plain h5py (both fsynced), on a n_side^3 box."""
    import os
    import time as _time
    from pathlib import Path

    import h5py

    from parsph.engine import Simulation
    from parsph.io.snapshot import PARALLEL_HDF5, snapshot_fields, write_snapshot
    from parsph.scene import load_scene

    scene = load_scene("box", [f"initial.n={n_side}", "run.snapshots=false"])
    with tempfile.TemporaryDirectory(dir=".") as tmp:
        tmp = comm.bcast(tmp, root=0)
        sim = Simulation(scene, comm=comm, out_dir=tmp, quiet=True)
        path = Path(tmp) / "collective.h5"
        comm.Barrier()
        t0 = _time.perf_counter()
        write_snapshot(path, sim)
        wall = _time.perf_counter() - t0
        result = {"case": "snapshot", "particles": sim.store.n, "ranks": comm.Get_size(),
                  "parallel_hdf5": PARALLEL_HDF5}
        if comm.Get_rank() == 0:
            size = path.stat().st_size
            plain = Path(tmp) / "plain.h5"
            t0 = _time.perf_counter()
            with h5py.File(plain, "w") as f:
                for name, ds in snapshot_fields(sim.store.names):
                    f.create_dataset(f"PartType0/{ds}", data=sim.store[name])
            fd = os.open(plain, os.O_RDONLY)
            os.fsync(fd)
            os.close(fd)
            serial = _time.perf_counter() - t0
            result.update(bytes=size, collective_seconds=wall, collective_MB_s=size / wall / 1e6,
                          serial_seconds=serial, serial_MB_s=plain.stat().st_size / serial / 1e6)
            print(f"bench snapshot: {sim.store.n:,} particles, {size / 1e6:.0f} MB, "
                  f"{comm.Get_size()} rank(s), parallel HDF5 {PARALLEL_HDF5}")
            print(f"  collective writer {result['collective_MB_s']:.0f} MB/s ({wall:.2f} s); "
                  f"plain h5py on one process {result['serial_MB_s']:.0f} MB/s ({serial:.2f} s)")
            if json_path:
                with open(json_path, "w") as f:
                    json.dump(result, f, indent=2)
        comm.Barrier()
    return result


def run_bench(case: str, n: int | None, steps: int, json_path: str | None, comm,
              sets: list[str] | None = None) -> dict:
    from parsph.engine import Simulation
    from parsph.errors import SceneError
    from parsph.scene import load_scene

    if case == "snapshot":
        return snapshot_bench(n or 100, comm, json_path)
    if case not in CASES:
        raise SceneError(f"unknown bench case '{case}': one of {', '.join(CASES)}, snapshot")
    name, case_sets = CASES[case]
    n = n or DEFAULT_N[case]
    sets = case_sets + [f"initial.n={n}", "run.snapshots=false", "run.t_end=1e9",
                        f"run.max_steps={steps + 1}"] + (sets or [])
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
    if scene.gravity is not None:
        result["theta"] = scene.gravity.theta
        result["rms_force_error"] = force_error(sim)
    if sim.domain.is_root:
        print(f"bench {case}: {sim.store.n} particles, {nranks} rank(s), N_N = {scene.n_neigh}, "
              f"{steps} steps")
        print(f"  {rate:,.0f} particle updates/s ({wall / steps * 1e3:.1f} ms/step); "
              f"first step incl. compile {compile_s:.1f} s")
        if "rms_force_error" in result:
            print(f"  rms force error {result['rms_force_error']:.2e} at theta = "
                  f"{result['theta']} (1000 particles against direct summation)")
        for k, v in sorted(result["phases_seconds_per_step"].items(), key=lambda kv: -kv[1]):
            print(f"  {k:<12}{v * 1e3:9.2f} ms/step")
        if json_path:
            with open(json_path, "w") as f:
                json.dump(result, f, indent=2)
    return result
