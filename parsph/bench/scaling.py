"""``parsph bench CASE --scaling`` and ``--volume``: strong scaling on this machine
and communication volume per rank at several rank counts, each rank count a
``parsph bench`` job started from this one process; the volume model projects
the measured bytes to large runs."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from parsph.bench.record import write_json
from parsph.parallel.launch import start_ranks


def _launcher(case: str, n: int | None, steps: int, sets: list[str] | None, tmp: str):
    """(launch(tag, ranks, n=None), finish(*runs)): start ``parsph bench`` processes
    (an MPI job past one rank, see :mod:`parsph.parallel.launch`) writing JSON into
    ``tmp``, and collect them."""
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
    write_json(json_path, result)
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
    write_json(json_path, result)
    return result
