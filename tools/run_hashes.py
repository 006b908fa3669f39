"""Fingerprints of short runs: a sha256 per case of the final particle fields
(in ID order) and the step history, to show that a change keeps every bit.

    .venv/bin/python tools/run_hashes.py > before.json          # on one rank
    mpirun -n 2 .venv/bin/python tools/run_hashes.py > two.json  # on two ranks

Relaxed stars and glasses are made afresh in a temporary PARSPH_CACHE unless
PARSPH_CACHE is set, so that the preparation is fingerprinted too."""
from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile

import numpy as np

CASES = {
    "sod": ("sod", ["run.max_steps=20"]),
    "sedov": ("sedov", ["initial.n=14", "run.max_steps=20"]),
    "sphere_heun_balsara": ("sphere", ["run.max_steps=10", "integrator.kind=heun",
                                       "viscosity.balsara=true"]),
    "box_iterative_gaussian": ("box", ["initial.n=10", "run.max_steps=10", "hydro.n_neigh=40",
                                       "hydro.h_method=iterative", "hydro.kernel=gaussian"]),
    "evrard": ("evrard", ["initial.n=2000", "run.max_steps=20"]),
    "plummer": ("plummer", ["initial.n=3000", "run.max_steps=20"]),
    "plummer_direct": ("plummer", ["initial.n=500", "run.max_steps=5", "gravity.method=direct"]),
    "noh": ("noh", ["initial.n=3000", "run.max_steps=20"]),
    "noh_conductivity": ("noh", ["initial.n=3000", "run.max_steps=20", "conductivity.alpha_u=1",
                                 "viscosity.reconstruct=false"]),
    "capture_quarter": ("capture", ["initial.n_1=1000", "initial.n_2=250", "gravity.theta=0.3",
                                    "run.max_steps=15"]),
    "evrard_block": ("evrard", ["initial.n=2000", "run.max_steps=3", "integrator.block_levels=4"]),
    "sedov_block": ("sedov", ["initial.n=14", "run.max_steps=2", "integrator.block_levels=5"]),
    "plummer_block": ("plummer", ["initial.n=3000", "run.max_steps=3",
                                  "integrator.block_levels=4"]),
    "density_contrast": ("embedded_polytrope", ["initial.n=1000", "initial.n_medium=2000",
                                                "initial.relax=0", "run.max_steps=20"]),
    "cloud": ("cloud_collapse", ["run.max_steps=10"]),
    "oscillating_polytrope": ("oscillating_polytrope", ["run.max_steps=10"]),
}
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
