"""``parsph bench CASE --scaling``: strong scaling on this machine, each run a
``parsph bench`` job started from this one process (:func:`launcher`, which
``--volume`` in :mod:`parsph.bench.volume` shares)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

from parsph.bench.record import write_json
from parsph.parallel.launch import start_ranks


def launcher(case: str, n: int | None, steps: int, sets: list[str] | None, tmp: str):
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


def scaling_bench(case: str, n: int | None, steps: int, json_path: str | None,
                  sets: list[str] | None = None) -> dict:
    """Strong scaling of ``case`` on this machine, run from one process that
    starts the others: one rank; two independent one-rank processes at once
    (the machine's own two-process ceiling: shared caches, memory bandwidth and
    clocks); ``mpirun -n 2``. (The bytes per rank at more ranks:
    :func:`parsph.bench.volume.volume_bench`.)"""
    with tempfile.TemporaryDirectory() as tmp:
        launch, finish = launcher(case, n, steps, sets, tmp)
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
