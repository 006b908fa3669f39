"""Compile (and cache) the numba kernels by running tiny versions of the
scene variants: one specialisation per combination of active terms.

numba compiles on one core, so on a machine with more the work runs in two
processes at once, split by kernel rather than by scene where it can be: both
halves share one cache, and a kernel one process has written the other loads
instead of compiling it again. The hydro half starts with the SPH searches
and loops (a small periodic box); the gravity half starts with what needs no
smoothing lengths (the tree walk of a fixed-softening Plummer sphere, the
multi-rank kernels), so that by the time it reaches the scenes with gas the
searches are cached. Under an MPI launcher (a rank must not start processes
that initialise MPI again) everything runs one after the other."""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

from parsph.errors import RunError

VARIANTS = [
    ("sod", ["initial.n_left=32", "run.t_end=0.002"]),
    ("sod", ["initial.n_left=32", "run.t_end=0.002", "integrator.kind=heun",
             "hydro.h_method=iterative", "hydro.kernel=gaussian"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20", "viscosity.balsara=true"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20", "viscosity.reconstruct=true",
             "conductivity.alpha_u=1"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20", "viscosity=off"]),
    ("box", ["initial.n=6", "run.max_steps=2", "hydro.n_neigh=20", "eos.kind=isothermal"]),
    ("evrard", ["initial.n=300", "run.max_steps=2"]),
    # block time steps: the active-subset variants of the search and gravity kernels
    ("evrard", ["initial.n=300", "run.max_steps=1", "integrator.block_levels=3"]),
    ("plummer", ["initial.n=300", "run.max_steps=2", "gravity.criterion=relative"]),
    # grad-h: the h solver, Omega and the softening terms (with hydro and gravity only)
    ("evrard", ["initial.n=300", "run.max_steps=2", "hydro.formulation=gradh"]),
    ("plummer", ["initial.n=300", "run.max_steps=2", "gravity.h_grav=gradh"]),
    ("plummer", ["initial.n=100", "run.max_steps=2", "gravity.method=direct",
                 "gravity.softening=plummer"]),
    # the tree walk alone: no smoothing lengths, so no neighbour search
    ("plummer", ["initial.n=300", "run.max_steps=2", "gravity.softening=plummer"]),
]
#: kernels compiled by calling them rather than by a run: the searches a short run may
#: not reach (kept pairs and the plain searches they stand in for), and the ghost
#: selection and subtree export that only a multi-rank run calls
KERNEL_SETS = ("kept", "parallel")


#: the two halves: every variant and kernel set once, ordered so that the two processes
#: seldom compile the same kernel at the same moment (numba's compile events replayed on
#: one shared cache chose it; cold warm-ups in turn with the order before, which had the
#: gravity half reach the k-th searches while the hydro half compiled them: 30.2 s
#: against 32.6 s and 33.0 s against 37.0 s, 2026-12-21)
PARTS = ([6, 5, 1, 0, 2, 7, 4, 3, "kept"], [13, 9, 11, "parallel", 8, 10, 12])
#: environment variables that mark a process as a rank of an MPI launcher
LAUNCHER_MARKS = ("OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE")


def warmup(verbose: bool = True, comm=None, jobs: int | None = None) -> float:
    """Compile every kernel variant; returns the seconds it took. ``jobs``: processes
    (default: 2 where the machine has two cores and no MPI launcher started this one)."""
    if jobs is None:
        jobs = 2 if (os.cpu_count() or 1) > 1 and not under_launcher() else 1
    t0 = time.perf_counter()
    if jobs > 1:
        _run_parts_at_once()
    else:
        run_part(every_item(), comm)
    dt = time.perf_counter() - t0
    if verbose:
        how = f"in {jobs} processes" if jobs > 1 else "in one process"
        print(f"parsph: numba kernels ready in {dt:.1f} s ({how}; a first compile takes "
              "tens of seconds, cached runs about a second)", flush=True)
    return dt


def under_launcher() -> bool:
    """Whether this process is a rank started by mpirun, srun or mpiexec."""
    return any(name in os.environ for name in LAUNCHER_MARKS)


def run_part(items, comm=None) -> None:
    """Run the warm-up ``items``: indices of VARIANTS and names of KERNEL_SETS."""
    from parsph.parallel.domain import self_comm, world

    world()  # MPI is initialised (on import) before numba starts its threads
    from parsph.engine import Simulation
    from parsph.scene import load_scene

    with tempfile.TemporaryDirectory() as tmp:
        for item in items:
            if item == "kept":
                from parsph.tree.kept_pairs import warm_kernels

                warm_kernels()
            elif item == "parallel":
                _parallel_kernels()
            else:
                name, sets = VARIANTS[int(item)]
                scene = load_scene(name, sets + ["run.snapshots=false"])
                Simulation(scene, comm=comm or self_comm(), out_dir=tmp, quiet=True).run()


def every_item() -> list:
    """All of the warm-up, in one process's order."""
    return [i for part in PARTS for i in part]


def _run_parts_at_once() -> None:
    """Each part of PARTS in a fresh Python process, all at once. The processes end
    with this one: a job script that stops the warm-up (a time-limit warning) and
    then removes its cache must not have them write into it afterwards."""
    me = str(os.getpid())
    procs = [subprocess.Popen([sys.executable, "-m", "parsph.warmup", ",".join(map(str, part)),
                               me], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for part in PARTS]

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, stop) if main else None
    try:
        errors = [p.communicate()[1] for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        if main:
            signal.signal(signal.SIGTERM, previous)
    for p, err in zip(procs, errors):
        if p.returncode != 0:
            tail = (err or "").strip().splitlines()[-1:] or ["(no message)"]
            raise RunError(f"warm-up: a compiling process failed with exit code "
                           f"{p.returncode}: {tail[0]}")


def _parallel_kernels() -> None:
    """The kernels only a multi-rank run calls (ghost selection, subtree export),
    on a tiny tree, so that a first `mpirun` does not compile them."""
    import numpy as np

    from parsph.parallel.essential import export_segments
    from parsph.parallel.halo import _group_max, _summary, mark_within
    from parsph.physics.gravity_laws import node_moments
    from parsph.tree import build_tree, morton_keys, sort_order
    from parsph.tree.groups import groups_of_range
    from parsph.tree.octree import node_hboxes, node_hmax

    pos = np.random.default_rng(0).uniform(size=(64, 3))
    keys = morton_keys(pos, np.zeros(3), 1.0)
    order = sort_order(keys, np.arange(64))
    pos = pos[order]
    t = build_tree(keys[order], pos, 8)
    h = np.full(64, 0.1)
    hmax = np.empty(t.n_nodes)
    node_hmax(t.start, t.end, t.next, t.leaf, h, hmax)
    groups = groups_of_range(t.leaf, t.start, t.end, t.next, 0, 64, 16)
    reach = _group_max(groups, t.start, t.end, h)
    _summary(groups, t.start, t.end, t.box_lo, t.box_hi, reach, 0.5 * h)
    glo, ghi = t.box_lo[groups].copy(), t.box_hi[groups].copy()
    mark = np.zeros(64, np.bool_)
    mark_within(pos, h, 0.5, glo, ghi, reach, t.start, t.end, t.next, t.leaf, t.box_lo,
                t.box_hi, hmax, np.zeros(3), mark)
    hlo, hhi = node_hboxes(t.start, t.end, t.next, t.leaf, pos, h)
    M, com, Q, size = node_moments(t.start, t.end, t.next, t.leaf, t.box_lo, t.box_hi, pos,
                                   np.ones(64))
    emit, top_of, rel = (np.empty(t.n_nodes, np.int64) for _ in range(3))
    opened = np.empty(t.n_nodes, np.bool_)
    one = np.zeros(1, np.int64)
    for criterion in (0, 1):
        export_segments(one, one, t.next, t.leaf, hlo, hhi, M, com, size, glo, ghi, reach,
                        reach, 0.25, criterion, 0.005, 1.0, emit, opened, top_of, rel)


def _end_with_parent(parent: int) -> None:
    """Have the kernel stop this process when the warm-up that started it ends, even
    by SIGKILL (Linux); exit at once if it has already gone."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        sys.exit(1)


if __name__ == "__main__":  # one part of a parallel warm-up: python -m parsph.warmup 0,1,2 PID
    _end_with_parent(int(sys.argv[2]))
    run_part(i if i in KERNEL_SETS else int(i) for i in sys.argv[1].split(","))
