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

from parsph.errors import SceneError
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
            with h5py.File(path, "r") as f:
                return _read(f, path, scene, share)
        except OSError as exc:
            raise SceneError(f"initial.file = '{p.file}': not a readable HDF5 file ({exc})") from None


def _read(f: h5py.File, path: Path, scene, share: Share) -> dict:
    if "PartType0" not in f:
        raise SceneError(f"{path}: no /PartType0 group (expected the GADGET/SWIFT layout)")
    g = f["PartType0"]
    if "Coordinates" not in g:
        raise SceneError(f"{path}: missing dataset /PartType0/Coordinates")
    n = g["Coordinates"].shape[0]
    lo, hi = share.rows(n)

    def need(name: str, shape_tail=()) -> np.ndarray:
        if name not in g:
            raise SceneError(f"{path}: missing dataset /PartType0/{name}")
        shape = g[name].shape
        if shape[1:] != shape_tail:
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
        if not table[0] > 0:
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
    bad = ~np.isfinite(arr.reshape(arr.shape[0], -1)).all(axis=1)
    if bad.any():
        raise SceneError(f"{path}: /PartType0/{name} has non-finite values; the first at index "
                         f"{lo + int(np.flatnonzero(bad)[0])}")


def _positive(arr: np.ndarray, path: Path, name: str, lo: int, allow_zero: bool = False) -> None:
    bad = arr < 0 if allow_zero else arr <= 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SceneError(f"{path}: /PartType0/{name} must be {'>= 0' if allow_zero else '> 0'}; "
                         f"index {lo + i} has {arr[i]:g}")
