"""Fingerprints of short runs: a sha256 per case of the final particle fields
(in ID order) and the step history, to show that a change keeps every bit.

    .venv/bin/python tools/run_hashes.py > before.json          # on one rank
    mpirun -n 2 .venv/bin/python tools/run_hashes.py > two.json  # on two ranks

Relaxed stars and glasses are made afresh in a temporary PARSPH_CACHE unless
PARSPH_CACHE is set, so that the preparation is fingerprinted too."""
from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

TESTS = Path(__file__).resolve().parents[1] / "tests" / "mpi" / "test_rank_independence.py"


def _test_cases() -> dict:
    """The CASES of the rank-independence tests (one list of cases for both)."""
    spec = importlib.util.spec_from_file_location("rank_independence_cases", TESTS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.CASES


#: the rank-independence cases of the test suite, and the catalogue scenes it lacks
CASES = dict(_test_cases(), **{
    "noh": ("noh", ["initial.n=3000", "run.max_steps=20"]),
    "capture_quarter": ("capture", ["initial.n_1=1000", "initial.n_2=250", "gravity.theta=0.3",
                                    "run.max_steps=15"]),
    "cloud": ("cloud_collapse", ["run.max_steps=10"]),
    "oscillating_polytrope": ("oscillating_polytrope", ["run.max_steps=10"]),
})
FIELDS = ("pos", "vel", "u", "h", "rho", "acc", "phi", "du")


def _simulation(scene, comm, out):
    try:  # a preparation step above the engine, where there is one
        from parsph.prepare import simulation
    except ImportError:
        from parsph.engine import Simulation
        return Simulation(scene, comm=comm, out_dir=out, quiet=True)
    return simulation(scene, comm=comm, out_dir=out, quiet=True)


def fingerprint(name: str, sets: list[str], comm, out: str) -> str:
    from parsph.scene import load_scene

    sim = _simulation(load_scene(name, sets + ["run.snapshots=false"]), comm, out)
    sim.run()
    digest = hashlib.sha256(np.array(sim.dt_history).tobytes())
    ids = np.concatenate(comm.allgather(sim.store["id"]))
    order = np.argsort(ids)
    for f in FIELDS:
        if f in sim.store:
            digest.update(f.encode())
            digest.update(np.concatenate(comm.allgather(sim.store[f]))[order].tobytes())
    return digest.hexdigest()[:20]


def main() -> None:
    from parsph.parallel.domain import world

    comm = world()
    only = sys.argv[1:] or list(CASES)
    if "PARSPH_CACHE" not in os.environ:
        cache = tempfile.mkdtemp(prefix="parsph-hash-cache-") if comm.Get_rank() == 0 else None
        os.environ["PARSPH_CACHE"] = comm.bcast(cache)
    result = {}
    for case in only:
        name, sets = CASES[case]
        with tempfile.TemporaryDirectory() as tmp:
            out = comm.bcast(tmp if comm.Get_rank() == 0 else None)
            result[case] = fingerprint(name, sets, comm, os.path.join(out, case))
        if comm.Get_rank() == 0:
            print(f"{case}: {result[case]}", file=sys.stderr, flush=True)
    if comm.Get_rank() == 0:
        print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
