"""Shared fixtures. Under MPI a failing test on any rank aborts the whole job,
so a failure can never leave the other ranks waiting in a collective."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.failed and item.config.getoption("--with-mpi", default=False):
        from mpi4py import MPI

        if MPI.COMM_WORLD.Get_size() > 1:
            rank = MPI.COMM_WORLD.Get_rank()
            sys.stderr.write(f"\n[rank {rank}] {item.nodeid} failed:\n{report.longreprtext}\n")
            sys.stderr.flush()
            MPI.COMM_WORLD.Abort(1)


def run_scene(name: str, sets: list[str], tmp_path, comm=None):
    """Run a catalogue scene in-process; return the finished Simulation."""
    from mpi4py import MPI

    from parsph.prepare import simulation
    from parsph.scene import load_scene

    scene = load_scene(name, sets)
    sim = simulation(scene, comm=comm if comm is not None else MPI.COMM_SELF,
                     out_dir=tmp_path, quiet=True)
    sim.run()
    return sim


def by_id(sim, name: str) -> np.ndarray:
    """A field of a simulation reordered by particle ID."""
    order = np.argsort(sim.store["id"])
    return sim.store[name][order]


@pytest.fixture
def run(tmp_path):
    def _run(name, sets=(), comm=None):
        return run_scene(name, list(sets), tmp_path, comm)
    return _run


@pytest.fixture(scope="session")
def checkout_numba_cache(tmp_path_factory) -> Path:
    """A NUMBA_CACHE_DIR that is the checkout's own warm kernel cache (the __pycache__
    folders `make warmup` filled), so that job-script tests give their jobs a shared,
    pre-warmed cache instead of compiling afresh in every job."""
    import os
    import shutil

    from parsph import numba_cache

    root = tmp_path_factory.mktemp("numba-checkout")
    folders = sorted({p.parent for p in numba_cache.sources()})
    for f, link in zip(folders, _cache_dirs_under(root, folders)):
        (f / "__pycache__").mkdir(exist_ok=True)
        link.symlink_to(f / "__pycache__", target_is_directory=True)
    stamp = numba_cache.PACKAGE / "__pycache__" / numba_cache.STAMP
    if stamp.exists():
        shutil.copy(stamp, root / numba_cache.STAMP)
    return root


def _cache_dirs_under(root: Path, folders: list) -> list:
    import os

    from parsph import numba_cache

    saved = os.environ.get("NUMBA_CACHE_DIR")
    os.environ["NUMBA_CACHE_DIR"] = str(root)
    try:
        return numba_cache.cache_dirs()
    finally:
        if saved is None:
            del os.environ["NUMBA_CACHE_DIR"]
        else:
            os.environ["NUMBA_CACHE_DIR"] = saved
