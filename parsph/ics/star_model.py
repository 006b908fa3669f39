"""Stars of an EOS that is not an ideal gas or a polytrope: their stored
hydrostatic models.

With eos.kind = 'ideal' or 'polytropic' a star is the Lane-Emden polytrope of
its index. With 'h2_he' (the tabulated hydrogen-helium gas) it is the
isentropic star of its mass and radius (or mass and central temperature)
solved with the EOS itself; with 'barotropic' or 'isothermal' (P(rho) given,
an isothermal envelope without a surface) the sphere of its mass within its
radius (:mod:`parsph.analysis.star_shooting`). The model needs the EOS, which
the generators do not reach: :mod:`parsph.prepare` solves it with the run's
EOS effect and stores it (``$PARSPH_CACHE/models``), one HDF5 file per
(EOS, units, mass, radius or central temperature, G), read here bit for bit on
every rank.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from parsph.analysis.hydrostatic import StarModel
from parsph.errors import SceneError
from parsph.ics.glass import cache_root, missing

#: the EOS kinds whose stars are solved models (the others are Lane-Emden polytropes)
MODEL_KINDS = ("h2_he", "barotropic", "isothermal")
#: of those, the ones with an energy equation: an isentropic star with a surface
ISENTROPIC_KINDS = ("h2_he",)
_ARRAYS = ("r", "m", "rho", "u", "P", "rho_adiabat", "u_adiabat")


@dataclass(frozen=True)
class StarModelRequest:
    """A stored hydrostatic model: the scene of its EOS (units and eos tables, as
    sorted JSON so that the request is hashable), the mass, and the radius or
    (radius 0) the central temperature in K."""

    scene_json: str
    mass: float
    radius: float
    central_temperature: float
    G: float

    @classmethod
    def of(cls, scene, mass: float, radius: float, central_temperature: float
           ) -> "StarModelRequest":
        raw = {"run": {"name": "star_model"}, "hydro": {}, "initial": {"kind": "lattice"},
               "eos": dataclasses.asdict(scene.eos)}
        if scene.units is not None:
            raw["units"] = dataclasses.asdict(scene.units)
        radius = 0.0 if central_temperature > 0.0 else float(radius)
        return cls(json.dumps(raw, sort_keys=True), float(mass), radius,
                   float(central_temperature), float(scene.gravity.G))

    @property
    def raw(self) -> dict:
        return json.loads(self.scene_json)

    @property
    def path(self) -> Path:
        text = json.dumps(dataclasses.asdict(self), sort_keys=True)
        digest = hashlib.sha256(text.encode()).hexdigest()[:16]
        return cache_root() / "models" / f"star_{self.raw['eos']['kind']}_{digest}.h5"

    def describe(self) -> str:
        size = (f"radius {self.radius:.6g}" if self.radius > 0.0 else
                f"central temperature {self.central_temperature:.6g} K")
        return (f"a hydrostatic model of a star of mass {self.mass:.6g} and {size} with "
                f"eos.kind = '{self.raw['eos']['kind']}'")


def star_request(scene, mass: float, radius: float, central_temperature: float = 0.0
                 ) -> StarModelRequest | None:
    """The stored model of this star, or None for a Lane-Emden polytrope (an ideal
    or polytropic EOS), after checking that the scene's EOS can have it."""
    kind = scene.eos.kind if scene.eos is not None else None
    if central_temperature > 0.0 and kind not in ISENTROPIC_KINDS:
        raise SceneError(f"initial.central_temperature needs a gas with a temperature "
                         f"(eos.kind = 'h2_he'); with eos.kind = {kind!r} give initial.radius")
    if kind not in MODEL_KINDS:
        return None
    return StarModelRequest.of(scene, mass, radius, central_temperature)


def read_model(req: StarModelRequest) -> StarModel:
    """The stored model (a SceneError saying how to make it if it is not there)."""
    if not req.path.exists():
        raise missing(req.describe(), req.path)
    with h5py.File(req.path, "r") as f:
        return StarModel(**{k: f[k][...] for k in _ARRAYS})


def write_model(req: StarModelRequest, model: StarModel, T: np.ndarray | None) -> None:
    """Store a model, with its temperature profile (K) where the EOS has one."""
    path = req.path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    with h5py.File(tmp, "w") as f:
        for k in _ARRAYS:
            f[k] = getattr(model, k)
        if T is not None:
            f["T"] = T
            f.attrs["central_temperature"] = float(T[0])
        f.attrs["request"] = json.dumps(dataclasses.asdict(req), sort_keys=True)
    tmp.replace(path)  # complete files only, even with two jobs storing at once


def model_temperature(req: StarModelRequest) -> np.ndarray | None:
    """The stored temperature profile (K), None for a barotrope."""
    with h5py.File(req.path, "r") as f:
        return f["T"][...] if "T" in f else None
