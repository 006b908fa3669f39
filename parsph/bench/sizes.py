"""``parsph bench CASE --sizes``: cost per step against particle number on one rank,
with the power-law, linear and N log N fits."""
from __future__ import annotations

import numpy as np

from parsph.bench.record import write_json
from parsph.bench.single import LATTICE, run_bench
from parsph.errors import ParsphError


def size_bench(case: str, sizes: list[int], steps: int, json_path: str | None, comm,
               sets: list[str] | None = None) -> dict:
    """Cost per step against particle number on one rank, with the fits
    t = a N^p, t = c N and t = N (a + b log2 N) (expected: linear for hydro,
    N log N for gravity)."""
    ns = [round(n ** (1.0 / 3.0)) if case in LATTICE else n for n in sizes]
    if len(set(ns)) < 2:  # a fit through one point says nothing
        raise ParsphError(f"--sizes {','.join(map(str, sizes))}: the fits need at least two "
                          "different particle numbers" + (" (lattice sides)" * (case in LATTICE)))
    rows = []
    for n_particles, n in zip(sizes, ns):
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
        write_json(json_path, result)
    return result
