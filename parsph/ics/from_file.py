"""Initial conditions from an HDF5 file in the GADGET/SWIFT layout: a parsph
snapshot, or GADGET-format HDF5 ICs made elsewhere. Every dataset is checked
before any rank computes: a problem names the dataset and the first bad index."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from parsph.errors import SceneError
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
    def generate(p: "FromFile.Params", scene) -> dict:
        path = Path(p.file)
        if not path.is_file():
            raise SceneError(f"initial.file = '{p.file}': no such file")
        try:
            with h5py.File(path, "r") as f:
                return _read(f, path, scene)
        except OSError as exc:
            raise SceneError(f"initial.file = '{p.file}': not a readable HDF5 file ({exc})") from None


def _read(f: h5py.File, path: Path, scene) -> dict:
    if "PartType0" not in f:
        raise SceneError(f"{path}: no /PartType0 group (expected the GADGET/SWIFT layout)")
    g = f["PartType0"]

    def need(name: str, shape_tail=()) -> np.ndarray:
        if name not in g:
            raise SceneError(f"{path}: missing dataset /PartType0/{name}")
        arr = np.asarray(g[name][...], dtype=np.float64)
        if arr.shape[1:] != shape_tail:
            raise SceneError(f"{path}: /PartType0/{name} has shape {arr.shape}, expected "
                             f"(n{''.join(', ' + str(t) for t in shape_tail)})")
        _finite(arr, path, name)
        return arr

    pos = need("Coordinates", (3,))
    n = pos.shape[0]
    vel = need("Velocities", (3,))
    if "Masses" in g:
        mass = need("Masses")
    else:
        table = f["Header"].attrs.get("MassTable", np.zeros(6)) if "Header" in f else np.zeros(6)
        if not table[0] > 0:
            raise SceneError(f"{path}: missing dataset /PartType0/Masses and no MassTable[0]")
        mass = np.full(n, float(table[0]))
    out = {"pos": pos, "vel": vel, "mass": mass}
    _positive(mass, path, "Masses")
    for name, arr in (("Velocities", vel), ("Masses", mass)):
        if arr.shape[0] != n:
            raise SceneError(f"{path}: /PartType0/{name} has {arr.shape[0]} entries, "
                             f"Coordinates {n}")
    if "ParticleIDs" in g:
        ids = np.asarray(g["ParticleIDs"][...], dtype=np.int64)
        order = np.argsort(ids, kind="stable")
        dup = np.flatnonzero(np.diff(ids[order]) == 0)
        if dup.size:
            first = int(min(order[dup[0]], order[dup[0] + 1]))
            raise SceneError(f"{path}: /PartType0/ParticleIDs has duplicates; the first is ID "
                             f"{ids[first]} at index {first}")
        out["id"] = ids
    if scene.energy_equation:
        out["u"] = need("InternalEnergy")
        _positive(out["u"], path, "InternalEnergy", allow_zero=True)
    if "SmoothingLength" in g:
        _positive(need("SmoothingLength"), path, "SmoothingLength")
    return out


def _finite(arr: np.ndarray, path: Path, name: str) -> None:
    bad = ~np.isfinite(arr.reshape(arr.shape[0], -1)).all(axis=1)
    if bad.any():
        raise SceneError(f"{path}: /PartType0/{name} has non-finite values; the first at index "
                         f"{int(np.flatnonzero(bad)[0])}")


def _positive(arr: np.ndarray, path: Path, name: str, allow_zero: bool = False) -> None:
    bad = arr < 0 if allow_zero else arr <= 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SceneError(f"{path}: /PartType0/{name} must be {'>= 0' if allow_zero else '> 0'}; "
                         f"index {i} has {arr[i]:g}")
