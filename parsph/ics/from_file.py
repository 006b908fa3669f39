"""Initial conditions from an HDF5 file in the GADGET/SWIFT layout: a parsph
snapshot, or GADGET-format HDF5 ICs made elsewhere. A rank reads only its rows
of each dataset (hyperslabs) and checks them before any rank computes: a
problem names the dataset and the first bad global index in the rank's rows
(the engine raises the lowest rank's error on every rank). Duplicate
ParticleIDs, which may lie in two ranks' rows, are found by the engine
(:func:`parsph.parallel.ids.first_duplicate`) without reading them whole."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from parsph.errors import H5_ERRORS, SceneError, h5_why
from parsph.ics.share import WHOLE, Share
from parsph.params import param


class FromFile:
    """Particles read from /PartType0 of an HDF5 file (Coordinates, Velocities,
    Masses or Header MassTable[0], ParticleIDs if present, InternalEnergy when
    the scene has an energy equation, SmoothingLength if present)."""

    kind = "file"

    @dataclass(frozen=True)
    class Params:
        file: str = param("ics.h5", "path of the HDF5 file (relative to the working folder)")

    @staticmethod
    def generate(p: "FromFile.Params", scene, share: Share = WHOLE) -> dict:
        path = Path(p.file)
        if not path.is_file():
            raise SceneError(f"initial.file = '{p.file}': no such file")
        try:
            f = h5py.File(path, "r")
        except OSError as exc:
            raise SceneError(f"initial.file = '{p.file}': not a readable HDF5 file "
                             f"({exc})") from None
        try:
            with f:
                return _read(f, path, scene, share)
        except H5_ERRORS as exc:  # damage past the superblock: HDF5's words say where
            raise SceneError(f"initial.file = '{p.file}': the file is damaged "
                             f"({h5_why(exc)})") from None


def _read(f: h5py.File, path: Path, scene, share: Share) -> dict:
    if "PartType0" not in f:
        raise SceneError(f"{path}: no /PartType0 group (expected the GADGET/SWIFT layout)")
    g = f["PartType0"]
    if "Coordinates" not in g:
        raise SceneError(f"{path}: missing dataset /PartType0/Coordinates")
    shape = g["Coordinates"].shape
    if shape is None or len(shape) != 2 or shape[1] != 3:
        raise SceneError(f"{path}: /PartType0/Coordinates must be an (N, 3) array, not of "
                         f"shape {shape}")
    n = shape[0]
    if n == 0:
        raise SceneError(f"{path}: /PartType0/Coordinates holds no particles")
    lo, hi = share.rows(n)

    def need(name: str, shape_tail=()) -> np.ndarray:
        if name not in g:
            raise SceneError(f"{path}: missing dataset /PartType0/{name}")
        shape = g[name].shape
        if shape is None or len(shape) == 0 or shape[1:] != shape_tail:
            raise SceneError(f"{path}: /PartType0/{name} has shape {shape}, expected "
                             f"(n{''.join(', ' + str(t) for t in shape_tail)})")
        if shape[0] != n:
            raise SceneError(f"{path}: /PartType0/{name} has {shape[0]} entries, "
                             f"Coordinates {n}")
        arr = np.asarray(g[name][lo:hi], dtype=np.float64)
        _finite(arr, path, name, lo)
        return arr

    out = {"pos": need("Coordinates", (3,)), "vel": need("Velocities", (3,))}
    if "Masses" in g:
        out["mass"] = need("Masses")
    else:
        table = f["Header"].attrs.get("MassTable", np.zeros(6)) if "Header" in f else np.zeros(6)
        table = np.ravel(table)  # a scalar or an empty attribute: no mass either
        if not (table.size and table[0] > 0):
            raise SceneError(f"{path}: missing dataset /PartType0/Masses and no MassTable[0]")
        out["mass"] = np.full(hi - lo, float(table[0]))
    _positive(out["mass"], path, "Masses", lo)
    out["id"] = _ids(g, path, n, lo, hi) if "ParticleIDs" in g else \
        np.arange(lo, hi, dtype=np.int64)
    if scene.energy_equation:
        out["u"] = need("InternalEnergy")
        _positive(out["u"], path, "InternalEnergy", lo, allow_zero=True)
    if "SmoothingLength" in g:
        _positive(need("SmoothingLength"), path, "SmoothingLength", lo)
    return out


def _ids(g, path: Path, n: int, lo: int, hi: int) -> np.ndarray:
    """Rows lo..hi of ParticleIDs (their uniqueness is the engine's check)."""
    shape = g["ParticleIDs"].shape
    if shape != (n,):
        raise SceneError(f"{path}: /PartType0/ParticleIDs has shape {shape}, expected ({n},)")
    return np.asarray(g["ParticleIDs"][lo:hi], dtype=np.int64)


def duplicate_message(p: "FromFile.Params", first: tuple[int, int]) -> str:
    """The error for a repeated ID (``first``: the smallest such ID, its first index)."""
    return (f"{Path(p.file)}: /PartType0/ParticleIDs has duplicates; the first is ID "
            f"{first[0]} at index {first[1]}")


def _finite(arr: np.ndarray, path: Path, name: str, lo: int) -> None:
    """Rows of global index lo.. are finite."""
    # over the trailing axes, not a reshape: a rank may get no rows (more ranks than rows)
    bad = ~np.isfinite(arr).all(axis=tuple(range(1, arr.ndim)))
    if bad.any():
        raise SceneError(f"{path}: /PartType0/{name} has non-finite values; the first at index "
                         f"{lo + int(np.flatnonzero(bad)[0])}")


def _positive(arr: np.ndarray, path: Path, name: str, lo: int, allow_zero: bool = False) -> None:
    bad = arr < 0 if allow_zero else arr <= 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SceneError(f"{path}: /PartType0/{name} must be {'>= 0' if allow_zero else '> 0'}; "
                         f"index {lo + i} has {arr[i]:g}")
