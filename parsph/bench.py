"""``parsph bench``: particle updates per second on standard cases.

hydro_box: 3D periodic box, 40^3 = 64,000 particles (perturbed lattice with
small random velocities), N_N = 50, M4 kernel, Monaghan-Gingold viscosity, all
particles active, one step = h + neighbours + density + force + KDK.
sedov: the 3D blast on 32^3; evrard: 51,000-particle collapse with gravity and
hydro; plummer: 100,000-particle Plummer sphere, gravity only (kernel softening).
Compilation is excluded (one untimed warm-up step) and reported separately;
the accuracy of the run is reported beside the speed (the relative change of
the total energy over the timed steps, and for gravity the rms force error).
"""
from __future__ import annotations

import json
import platform

import tempfile

import numpy as np

from parsph import measure
from parsph.analysis.errors import force_error

CASES = {
    "hydro_box": ("box", []),
    "sedov": ("sedov", []),
    "evrard": ("evrard", ["run.t_end=1e9"]),
    "plummer": ("plummer", []),
}
#: lattice points per axis (hydro_box, sedov) or particles (evrard, plummer) when --n is not given
DEFAULT_N = {"hydro_box": 40, "sedov": 32, "evrard": 51000, "plummer": 100000}
#: cases whose --n counts lattice points per axis
LATTICE = ("hydro_box", "sedov")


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
        write_snapshot(path, sim.view)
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
            _write_json(json_path, result)
        comm.Barrier()
    return result


def run_bench(case: str, n: int | None, steps: int, json_path: str | None, comm,
              sets: list[str] | None = None) -> dict:
    from parsph.errors import SceneError
    from parsph.io.diagnostics import conserved
    from parsph.prepare import simulation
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
        sim = simulation(scene, comm=comm, out_dir=tmp, quiet=True)
        # the first step compiles whatever the first evaluation did not
        compile_s = measure.warm(lambda: (sim.initialise(), sim.step()))
        # zeroed in place: the engine's parts hold this Timers object, not the attribute
        sim.timers.total = dict.fromkeys(sim.timers.total, 0.0)
        dom = sim.domain
        sent0, recv0, dom.exchange_totals = dom.bytes_sent, dom.bytes_received, {}
        gath0 = dom.bytes_gathered
        e0 = conserved(sim.view)
        _, wall = measure.timed(lambda: [sim.step() for _ in range(steps)], dom.barrier)
        e1 = conserved(sim.view)
        sim.output.close()
    nranks = dom.size
    n_total = dom.n_total()
    rate = n_total * steps / wall
    per_rank = np.array(dom.allgather([(dom.bytes_sent - sent0) / steps,
                                       (dom.bytes_received - recv0) / steps,
                                       dom.exchange_totals.get("ghosts", 0) / steps,
                                       dom.exchange_totals.get("imported nodes", 0) / steps,
                                       int(sim.store["cost"].sum()),
                                       (dom.bytes_gathered - gath0) / steps]))
    result = {
        "case": case, "particles": n_total, "ranks": nranks, "steps": steps,
        "n_neigh": scene.n_neigh, "seconds_per_step": wall / steps,
        "updates_per_second": rate, "updates_per_second_per_rank": rate / nranks,
        "first_step_seconds_incl_compile": compile_s,
        "phases_seconds_per_step": {k: v / steps for k, v in sim.timers.total.items() if v > 0},
        "machine": platform.processor() or platform.machine(),
        "bytes_sent_per_rank_per_step": per_rank[:, 0].tolist(),
        "bytes_received_per_rank_per_step": per_rank[:, 1].tolist(),
        "bytes_gathered_per_rank_per_step": per_rank[:, 5].tolist(),
        "ghosts_per_rank": per_rank[:, 2].tolist(),
        "imported_nodes_per_rank": per_rank[:, 3].tolist(),
        "cost_imbalance": float(per_rank[:, 4].max() / per_rank[:, 4].mean()),
        "energy_error": _energy_error(e0, e1, scene.gravity is not None),
    }
    if scene.gravity is not None:
        result["theta"] = scene.gravity.theta
        result["rms_force_error"] = force_error(sim)
    if sim.domain.is_root:
        print(f"bench {case}: {n_total} particles, {nranks} rank(s), N_N = {scene.n_neigh}, "
              f"{steps} steps")
        print(f"  {rate:,.0f} particle updates/s ({wall / steps * 1e3:.1f} ms/step); "
              f"first step incl. compile {compile_s:.1f} s")
        print(f"  energy error over the timed steps {result['energy_error']:.2e} "
              f"(|Delta E| / |E|)")
        if "rms_force_error" in result:
            print(f"  rms force error {result['rms_force_error']:.2e} at theta = "
                  f"{result['theta']} (1000 particles against direct summation)")
        for k, v in sorted(result["phases_seconds_per_step"].items(), key=lambda kv: -kv[1]):
            print(f"  {k:<12}{v * 1e3:9.2f} ms/step")
        if nranks > 1:
            print(f"  per rank and step: sent {per_rank[:, 0].mean() / 1e6:.3f} MB (max "
                  f"{per_rank[:, 0].max() / 1e6:.3f}), {per_rank[:, 2].mean():.0f} ghosts, "
                  f"{per_rank[:, 3].mean():.0f} imported nodes; cost imbalance "
                  f"{result['cost_imbalance']:.3f}")
        _write_json(json_path, result)
    return result


def _write_json(path: str | None, result: dict) -> None:
    if path:
        with open(path, "w") as f:
            json.dump(result, f, indent=2)


def _energy_error(e0: dict, e1: dict, gravity: bool) -> float:
    """|E_1 - E_0| / |E_0| of the total energy (the time-integrated potential with
    gravity, as the run diagnostics use; kinetic + thermal otherwise)."""
    key = "E_tot_int" if gravity else "E_tot"
    return abs(e1[key] - e0[key]) / max(abs(e0[key]), 1e-300)


def size_bench(case: str, sizes: list[int], steps: int, json_path: str | None, comm,
               sets: list[str] | None = None) -> dict:
    """Cost per step against particle number on one rank, with the fits
    t = a N^p, t = c N and t = N (a + b log2 N) (expected: linear for hydro,
    N log N for gravity)."""
    rows = []
    for n_particles in sizes:
        n = round(n_particles ** (1.0 / 3.0)) if case in LATTICE else n_particles
        if comm.Get_rank() == 0:
            print(f"cost against N, bench {case}: {n_particles:,} particles ...", flush=True)
        r = run_bench(case, n, steps, None, comm, sets)
        rows.append({"particles": r["particles"], "seconds_per_step": r["seconds_per_step"],
                     "updates_per_second": r["updates_per_second"],
                     "phases_seconds_per_step": r["phases_seconds_per_step"]})
    N = np.array([r["particles"] for r in rows], float)
    t = np.array([r["seconds_per_step"] for r in rows])
    p, loga = np.polyfit(np.log(N), np.log(t), 1)
    # t = N (a + b log2 N): the cost per particle grows with the tree depth
    b, a = np.polyfit(np.log2(N), t / N, 1) if N.size > 1 else (0.0, float(t[0] / N[0]))
    lin = float(np.sum(N * t) / np.sum(N * N))
    spread = lambda model: float(np.max(np.abs(model / t - 1.0)))  # noqa: E731
    result = {"case": case, "steps": steps, "rows": rows,
              "power_law": {"a": float(np.exp(loga)), "p": float(p),
                            "max_rel_dev": spread(np.exp(loga) * N ** p)},
              "n_log_n": {"a": float(a), "b": float(b),
                          "max_rel_dev": spread(N * (a + b * np.log2(N)))},
              "linear": {"c": lin, "max_rel_dev": spread(lin * N)}}
    if comm.Get_rank() == 0:
        print(f"{'particles':>12}{'s/step':>10}{'updates/s':>12}{'us/particle':>13}")
        for r in rows:
            print(f"{r['particles']:>12,}{r['seconds_per_step']:>10.3f}"
                  f"{r['updates_per_second']:>12,.0f}"
                  f"{r['seconds_per_step'] / r['particles'] * 1e6:>13.2f}")
        print(f"fit t = a N^p: p = {p:.3f} (worst point off by "
              f"{result['power_law']['max_rel_dev']:.1%}); t = c N: worst "
              f"{result['linear']['max_rel_dev']:.1%}; t = N (a + b log2 N): a = {a * 1e6:.3g} "
              f"us, b = {b * 1e6:.3g} us, worst {result['n_log_n']['max_rel_dev']:.1%}")
        _write_json(json_path, result)
    return result


def _launcher(case: str, n: int | None, steps: int, sets: list[str] | None, tmp: str):
    """(launch(tag, ranks, n=None), finish(*runs)): start ``parsph bench`` processes
    (an MPI job past one rank, see :mod:`parsph.parallel.launch`) writing JSON into
    ``tmp``, and collect them."""
    import os
    import subprocess
    import sys

    from parsph.parallel.launch import start_ranks

    extra = [a for kv in (sets or []) for a in ("--set", kv)]

    def launch(tag: str, ranks: int, n_case: int | None = None):
        out = os.path.join(tmp, f"{tag}.json")
        size = n_case or n
        argv = [sys.executable, "-m", "parsph", "bench", case, "--steps", str(steps)]
        argv += (["--n", str(size)] if size else []) + extra + ["--json", out]
        return out, start_ranks(ranks, argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True)

    def finish(*runs) -> list[dict]:
        got = []
        for out, proc in runs:
            _, err = proc.communicate()
            if proc.returncode != 0:
                raise RuntimeError(f"bench process failed:\n{err[-2000:]}")
            with open(out) as f:
                got.append(json.load(f))
        return got

    return launch, finish


#: the projection grid of :func:`volume_bench`
PROJECT_RANKS = (64, 256, 1024)
PROJECT_PARTICLES = (10**7, 10**8, 10**9)
#: assumed interconnect for the projected communication time (InfiniBand EDR-class)
LINK_BYTES_PER_S = 10e9


def volume_bench(case: str, n: int | None, ranks: list[int], steps: int, json_path: str | None,
                 sets: list[str] | None = None) -> dict:
    """Communication volume per rank and step at each rank count (oversubscribed
    ranks count bytes correctly, their speed means nothing), split into the
    point-to-point exchanges (ghosts, imported subtrees, migration) and the
    allgathers, which every rank receives whole; then the model of
    :func:`volume_model` projected to P = 64..1024 ranks and N = 10^7..10^9."""
    with tempfile.TemporaryDirectory() as tmp:
        launch, finish = _launcher(case, n, steps, sets, tmp)
        print(f"volume of bench {case}: one rank (the compute time) ...", flush=True)
        one, = finish(launch("one", 1))
        runs = {}
        for p in ranks:
            print(f"  communication volume at -n {p} ...", flush=True)
            runs[p], = finish(launch(f"vol{p}", p))
    N = runs[ranks[0]]["particles"]
    measured = {}
    for p in ranks:
        recv = float(np.mean(runs[p]["bytes_received_per_rank_per_step"]))
        gath = float(np.mean(runs[p]["bytes_gathered_per_rank_per_step"]))
        measured[int(p)] = {"received_MB": recv / 1e6, "p2p_MB": (recv - gath) / 1e6,
                            "gathered_MB": gath / 1e6,
                            "ghosts": float(np.mean(runs[p]["ghosts_per_rank"])),
                            "imported_nodes": float(np.mean(runs[p]["imported_nodes_per_rank"])),
                            "cost_imbalance": runs[p]["cost_imbalance"]}
    result = {"case": case, "particles": N, "steps": steps, "measured": measured,
              **volume_model(N, measured, 1e6 * one["seconds_per_step"] / N)}
    print(f"bench {case} {N:,} particles: received per rank and step")
    print(f"{'ranks':<7}{'p2p MB':>9}{'allgather MB':>14}{'ghosts':>9}{'imp. nodes':>12}"
          f"{'imbalance':>11}")
    for p, m in measured.items():
        print(f"{p:<7}{m['p2p_MB']:>9.3f}{m['gathered_MB']:>14.4f}{m['ghosts']:>9.0f}"
              f"{m['imported_nodes']:>12.0f}{m['cost_imbalance']:>11.3f}")
    f = result["fit"]
    print(f"p2p: (N/P)^{f['p2p_q_free']:.3f} over the measured ranks (domains still open on "
          f"some sides); projected as {f['p2p_anchor_MB']:.3g} MB x ((N/P) / "
          f"{f['p2p_anchor_n']:.3g})^(2/3) from -n {f['p2p_anchor_ranks']}")
    print(f"allgather = {f['gathered_c1']:.3g} N (P-1)/P + {f['gathered_c2']:.3g} (P-1) bytes")
    print(f"projection (link {LINK_BYTES_PER_S / 1e9:.0f} GB/s, compute "
          f"{result['compute_us_per_particle_one_rank']:.2f} us per particle update as "
          f"measured on one core):")
    print(f"{'N':>8}{'P':>6}{'p2p MB':>9}{'allgather MB':>14}{'comm s':>9}{'compute s':>11}")
    for r in result["projection"]:
        print(f"{r['particles']:>8.0e}{r['ranks']:>6}{r['p2p_MB']:>9.1f}{r['gathered_MB']:>14.1f}"
              f"{r['comm_seconds']:>9.3f}{r['compute_seconds']:>11.2f}")
    _write_json(json_path, result)
    return result


def volume_model(n_particles: int, measured: dict, us_per_particle: float) -> dict:
    """Fit and projection of measured volumes ({ranks: {"p2p_MB", "gathered_MB"}}).

    Point-to-point bytes follow a domain's surface, (N/P)^(2/3), once every domain
    has neighbours on all sides; at the few ranks measured here the first cuts are
    slabs with one or two faces, so the free power-law fit comes out flatter, and the
    projection anchors the 2/3 law at the largest rank count measured. Allgathered
    bytes (ghost-request boxes per 256 particles, top-leaf records) are fitted as
    c1 N (P-1)/P + c2 (P-1)."""
    ranks = sorted(measured)
    P = np.array(ranks, float)
    p2p = np.array([measured[p]["p2p_MB"] for p in ranks]) * 1e6
    gath = np.array([measured[p]["gathered_MB"] for p in ranks]) * 1e6
    q_free = float(np.polyfit(np.log(n_particles / P), np.log(p2p), 1)[0]) if P.size > 1 \
        else float("nan")
    anchor_n = n_particles / P[-1]
    basis = np.column_stack([n_particles * (P - 1) / P, P - 1])
    (c1, c2), *_ = np.linalg.lstsq(basis, gath, rcond=None)
    rows = []
    for n_proj in PROJECT_PARTICLES:
        for p_proj in PROJECT_RANKS:
            pp = float(p2p[-1] * (n_proj / p_proj / anchor_n) ** (2.0 / 3.0))
            gg = float(c1 * n_proj * (p_proj - 1) / p_proj + c2 * (p_proj - 1))
            rows.append({"particles": n_proj, "ranks": p_proj, "p2p_MB": pp / 1e6,
                         "gathered_MB": gg / 1e6, "comm_seconds": (pp + gg) / LINK_BYTES_PER_S,
                         "compute_seconds": n_proj / p_proj * us_per_particle * 1e-6})
    return {"fit": {"p2p_q_free": q_free, "p2p_anchor_ranks": int(P[-1]),
                    "p2p_anchor_n": anchor_n, "p2p_anchor_MB": float(p2p[-1]) / 1e6,
                    "gathered_c1": float(c1), "gathered_c2": float(c2)},
            "compute_us_per_particle_one_rank": us_per_particle,
            "link_bytes_per_s": LINK_BYTES_PER_S, "projection": rows}


def scaling_bench(case: str, n: int | None, steps: int, json_path: str | None,
                  sets: list[str] | None = None) -> dict:
    """Strong scaling of ``case`` on this machine, run from one process that
    starts the others: one rank; two independent one-rank processes at once
    (the machine's own two-process ceiling: shared caches, memory bandwidth and
    clocks); ``mpirun -n 2``. (The bytes per rank at more ranks: :func:`volume_bench`.)"""
    with tempfile.TemporaryDirectory() as tmp:
        launch, finish = _launcher(case, n, steps, sets, tmp)
        print(f"scaling of bench {case}: one rank ...", flush=True)
        one, = finish(launch("one", 1))
        print("  two independent one-rank processes at once (the ceiling) ...", flush=True)
        pair = finish(launch("pair_a", 1), launch("pair_b", 1))
        print("  mpirun -n 2 ...", flush=True)
        two, = finish(launch("two", 2))
    ceiling = sum(r["updates_per_second"] for r in pair)
    r1, r2 = one["updates_per_second"], two["updates_per_second"]
    result = {"case": case, "particles": one["particles"], "steps": steps,
              "one_rank": r1, "two_independent": ceiling, "two_ranks": r2,
              "speedup": r2 / r1, "ceiling_speedup": ceiling / r1,
              "efficiency_vs_ceiling": r2 / ceiling, "efficiency_vs_ideal": r2 / (2 * r1),
              "runs": {"one": one, "pair": pair, "two": two}}
    print(f"{'':<34}{'updates/s':>12}{'speed-up':>10}")
    print(f"{'one rank':<34}{r1:>12,.0f}{1.0:>10.2f}")
    print(f"{'two independent one-rank runs':<34}{ceiling:>12,.0f}{ceiling / r1:>10.2f}")
    print(f"{'mpirun -n 2':<34}{r2:>12,.0f}{r2 / r1:>10.2f}")
    print(f"parallel efficiency at -n 2: {r2 / ceiling:.1%} of this machine's two-process "
          f"ceiling ({r2 / (2 * r1):.1%} of 2x one rank)")
    _write_json(json_path, result)
    return result


def _run_to_end(scene, comm) -> dict:
    """Wall time of one run from t = 0 to the scene's t_end (the first evaluation and
    its compile excluded), its particle updates and its energy error."""
    from parsph.io.diagnostics import conserved
    from parsph.prepare import simulation

    with tempfile.TemporaryDirectory() as tmp:
        sim = simulation(scene, comm=comm, out_dir=comm.bcast(tmp, root=0), quiet=True)
        sim.initialise()
        e0 = conserved(sim.view)
        _, wall = measure.timed(sim.advance, sim.domain.barrier)
        e1 = conserved(sim.view)
        sim.output.close(final_snapshot=False)
    dom, work = sim.domain, sim.work
    return {"wall_seconds": wall, "steps": sim.step_count,
            "force_evaluations": work["evaluations"],
            "particle_updates": measure.particle_updates(sim),
            "woken": int(dom.sum(work["woken"])),
            "energy_error": _energy_error(e0, e1, scene.gravity is not None),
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

    # one step of the block scheme compiles its kernels (the global run's are a subset)
    measure.warm(lambda: _run_to_end(scene(levels, ("run.max_steps=1",)), comm))
    g, b = _run_to_end(scene(0), comm), _run_to_end(scene(levels), comm)
    result = {"case": "block", "scene": scene_name, "levels": levels, "sets": base,
              "ranks": comm.Get_size(), "global": g, "block": b,
              "speedup": g["wall_seconds"] / b["wall_seconds"],
              "update_ratio": g["particle_updates"] / b["particle_updates"],
              "energy_error_ratio": b["energy_error"] / max(g["energy_error"], 1e-300)}
    if comm.Get_rank() == 0:
        print(f"bench block: {scene_name} to t = {load_scene(scene_name, base).run.t_end:g}, "
              f"{levels} levels, {comm.Get_size()} rank(s)")
        for label, r in (("global", g), ("block", b)):
            print(f"  {label:<7}{r['wall_seconds']:9.2f} s  {r['steps']:6d} steps "
                  f"{r['force_evaluations']:6d} evaluations {r['particle_updates']:12,d} updates"
                  f"  energy error {r['energy_error']:.2e}" +
                  (f"  woken {r['woken']:,}" if label == "block" else ""))
        print(f"  block steps: {result['speedup']:.2f}x faster, {result['update_ratio']:.2f}x "
              f"fewer updates, energy error x {result['energy_error_ratio']:.2f}")
        _write_json(json_path, result)
    return result
