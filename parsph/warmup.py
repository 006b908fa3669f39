"""Compile (and cache) the numba kernels by running tiny versions of the
scene variants: one specialisation per combination of active terms."""
from __future__ import annotations

import tempfile
import time

VARIANTS = [
    ("sod", ["initial.n_left=32", "run.t_end=0.002"]),
    ("sod", ["initial.n_left=32", "run.t_end=0.002", "integrator.kind=heun",
             "hydro.h_method=iterative", "hydro.kernel=gaussian"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20", "viscosity.balsara=true"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20", "viscosity=off"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20", "eos.kind=isothermal"]),
    ("evrard", ["initial.n=300", "run.max_steps=2"]),
    ("plummer", ["initial.n=300", "run.max_steps=2", "gravity.criterion=relative"]),
    ("plummer", ["initial.n=100", "run.max_steps=2", "gravity.method=direct",
                 "gravity.softening=plummer"]),
]


def warmup(verbose: bool = True, comm=None) -> float:
    from mpi4py import MPI  # noqa: F401  (initialise MPI before numba threads)

    from parsph.engine import Simulation
    from parsph.scene import load_scene

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for name, sets in VARIANTS:
            scene = load_scene(name, sets + ["run.snapshots=false"])
            Simulation(scene, comm=comm, out_dir=tmp, quiet=True).run()
    dt = time.perf_counter() - t0
    if verbose:
        print(f"parsph: numba kernels ready in {dt:.1f} s "
              "(a first compile takes tens of seconds; cached runs about a second)", flush=True)
    return dt
