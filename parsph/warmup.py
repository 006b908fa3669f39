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
]


def warmup(verbose: bool = True, comm=None) -> float:
    from parsph.parallel.domain import world

    world()  # MPI is initialised (on import) before numba starts its threads
    from parsph.engine import Simulation
    from parsph.scene import load_scene

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for name, sets in VARIANTS:
            scene = load_scene(name, sets + ["run.snapshots=false"])
            Simulation(scene, comm=comm, out_dir=tmp, quiet=True).run()
    _parallel_kernels()
    dt = time.perf_counter() - t0
    if verbose:
        print(f"parsph: numba kernels ready in {dt:.1f} s "
              "(a first compile takes tens of seconds; cached runs about a second)", flush=True)
    return dt


def _parallel_kernels() -> None:
    """The kernels only a multi-rank run calls (ghost selection, subtree export),
    on a tiny tree, so that a first `mpirun` does not compile them."""
    import numpy as np

    from parsph.parallel.essential import export_walk
    from parsph.parallel.halo import _group_max, mark_within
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
    glo, ghi = t.box_lo[groups].copy(), t.box_hi[groups].copy()
    mark = np.zeros(64, np.bool_)
    mark_within(pos, h, 0.5, glo, ghi, reach, t.start, t.end, t.next, t.leaf, t.box_lo,
                t.box_hi, hmax, np.zeros(3), mark)
    hlo, hhi = node_hboxes(t.start, t.end, t.next, t.leaf, pos, h)
    M, com, Q, size = node_moments(t.start, t.end, t.next, t.leaf, t.box_lo, t.box_hi, pos,
                                   np.ones(64))
    emit = np.empty(t.n_nodes, np.int64)
    opened = np.empty(t.n_nodes, np.bool_)
    for criterion in (0, 1):
        export_walk(np.int64(0), t.next[0], t.next, t.leaf, hlo, hhi, M, com, size, glo, ghi,
                    reach, reach, 0.25, criterion, 0.005, 1.0, emit, opened)
