"""parsph: smoothed particle hydrodynamics with self-gravity on MPI ranks.

From Python (docs/python.md)::

    import parsph
    scene = parsph.Scene("sod").set("viscosity.alpha", 0.5)
    folder = parsph.run(scene, out="runs/sod_a05")
    snap = parsph.load("runs/sod_a05/snap_0004.h5")
    snap["Density"], snap.time, snap.scene

The names below load on first use, so that ``import parsph`` stays cheap (no
MPI, no h5py, no numba kernels until a run or a file needs them).
"""
from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

from parsph import numba_cache as _numba_cache  # noqa: E402

_numba_cache.refresh()  # before any kernel loads from the cache

#: public name -> the module that defines it
_EXPORTS = {"Scene": "parsph.api.scene", "run": "parsph.api.running",
            "load": "parsph.api.folder", "Snapshot": "parsph.api.snapshot",
            "RunFolder": "parsph.api.folder", "TimeSeries": "parsph.api.folder",
            "ParsphError": "parsph.errors", "SceneError": "parsph.errors",
            "RunError": "parsph.errors"}
__all__ = sorted(_EXPORTS)

def __getattr__(name: str) -> Any:
    """The public names, imported when first asked for."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'parsph' has no attribute '{name}'")
    import importlib

    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
