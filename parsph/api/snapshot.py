"""``parsph.load`` of one snapshot: named fields as unyt arrays in the scene's
units, the time, the step and the scene the snapshot came from."""
from __future__ import annotations

import json
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from parsph.errors import H5_ERRORS, ParsphError, h5_why
from parsph.particles import FIELDS

if TYPE_CHECKING:
    from unyt import UnitRegistry, unyt_array, unyt_quantity

    from parsph.api.scene import Scene

#: snapshot dataset -> (length, mass, time) exponents of its unit
DATASET_DIMS = {spec.dataset: spec.dims for spec in FIELDS.values() if spec.dataset}
#: the particle store's short names of the datasets ("rho" for "Density")
ALIASES = {name: spec.dataset for name, spec in FIELDS.items() if spec.dataset}


def not_a_snapshot(path, why: str) -> ParsphError:
    """The one-line error of a file that is not a parsph snapshot."""
    return ParsphError(f"'{path}' is not a readable parsph snapshot ({why})")


class Snapshot:
    """One snapshot file (``snap_NNNN.h5``, a checkpoint, or GADGET-layout initial
    conditions): ``snap["Density"]`` or ``snap["rho"]`` is a unyt array in code
    units (``.to("g/cm**3")``, ``.in_cgs()`` where the scene has physical units);
    ``snap.time``, ``snap.step``, ``snap.scene``, ``snap.fields``."""

    def __init__(self, path: str | Path) -> None:
        import h5py

        self.path = Path(path)
        if not self.path.is_file():
            raise not_a_snapshot(path, "no such file" if not self.path.exists() else
                                 "a folder: load() reads it as a run folder, 'parsph movie' "
                                 "animates it")
        if not h5py.is_hdf5(self.path):
            raise not_a_snapshot(path, "not an HDF5 file")
        try:
            with h5py.File(self.path, "r") as f:
                self._read_header(f)
        except H5_ERRORS as exc:  # a damaged file: HDF5's words say where
            raise not_a_snapshot(path, h5_why(exc)) from None
        self._cache: dict[str, np.ndarray] = {}

    def _read_header(self, f) -> None:
        from parsph.units import Units

        for group in ("Header", "PartType0"):
            if group not in f:
                raise ValueError(f"an HDF5 file without /{group}")
        h = f["Header"].attrs
        self._time = float(h["Time"])
        #: spatial dimensions of the run (1, 2 or 3; positions always have 3 columns)
        self.dim: int = int(h.get("Dimension", 3))
        #: the step the snapshot was written at (0 for files from elsewhere)
        self.step: int = int(h.get("Step", 0))
        self.fields: tuple[str, ...] = tuple(f["PartType0"])
        #: number of particles
        shape = f["PartType0"][self.fields[0]].shape if self.fields else None
        self.n: int = int(shape[0]) if shape else 0  # None or (): no rows (a scalar)
        params = f["Parameters"].attrs if "Parameters" in f else {}
        self.source: dict | None = json.loads(params["scene_json"]) \
            if "scene_json" in params else None
        u = f["Units"].attrs if "Units" in f else {}
        cgs = [float(u.get(k, 1.0)) for k in ("UnitLength_in_cm", "UnitMass_in_g",
                                              "UnitTime_in_s")]
        #: the code units (:class:`parsph.units.Units`) of the scene
        self.units = Units(*cgs, physical=self._physical(cgs))

    def _physical(self, cgs: list[float]) -> bool:
        """Physical units where the scene names them (files from elsewhere: where
        /Units differs from 1)."""
        if self.source is None:
            return any(c != 1.0 for c in cgs)
        from parsph.scene.tables import UnitsParams
        from parsph.scene.validate import build_params
        from parsph.units import Units

        table = self.source.get("units")
        return table is not None and Units.from_scene(
            build_params("units", UnitsParams, table)).physical

    @cached_property
    def registry(self) -> "UnitRegistry":
        """The unyt registry of this snapshot's code units."""
        return self.units.unit_registry()

    @property
    def time(self) -> "unyt_quantity":
        """The snapshot's time (a unyt quantity in code_time)."""
        from unyt import unyt_quantity

        return unyt_quantity(self._time, "code_time", registry=self.registry)

    @cached_property
    def scene(self) -> "Scene":
        """The scene the snapshot came from (:class:`parsph.Scene`), overrides included."""
        from parsph.api.scene import Scene

        if self.source is None:
            raise ParsphError(f"'{self.path}' holds no scene (/Parameters/scene_json): "
                              "it was not written by parsph")
        return Scene.from_dict(self.source)

    def dataset(self, name: str) -> str:
        """The dataset of a field name or alias; a one-line error naming the fields."""
        from parsph.scene.validate import nearest

        if not isinstance(name, str):
            raise ParsphError(f"a field is named by a string (e.g. 'Density'), not {name!r}")
        ds = name if name in self.fields else ALIASES.get(name)
        if ds in self.fields:
            return ds
        known = list(self.fields) + [a for a, d in ALIASES.items() if d in self.fields]
        hint = nearest(name, known).replace("valid keys:", "its fields are")
        raise ParsphError(f"no field '{name}' in '{self.path}': {hint}")

    def __getitem__(self, name: str) -> "unyt_array":
        """A field as a unyt array in code units (``name``: dataset or store name)."""
        from unyt import unyt_array

        from parsph.units import code_unit

        ds = self.dataset(name)
        if ds not in self._cache:
            import h5py

            try:
                with h5py.File(self.path, "r") as f:
                    self._cache[ds] = f["PartType0"][ds][...]
            except H5_ERRORS as exc:  # damage past the header, or the file changed since
                raise not_a_snapshot(self.path, f"/PartType0/{ds}: {h5_why(exc)}") from None
        # a copy: changing the array in place must not change the next read
        return unyt_array(self._cache[ds].copy(), code_unit(DATASET_DIMS.get(ds, (0, 0, 0))),
                          registry=self.registry)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and (name in self.fields or ALIASES.get(name) in self.fields)

    def __iter__(self):
        """The dataset names, as ``keys()`` (``snap.n`` counts the particles)."""
        return iter(self.fields)

    def __len__(self) -> int:
        return len(self.fields)

    def keys(self) -> tuple[str, ...]:
        """The dataset names (as ``fields``)."""
        return self.fields

    def __repr__(self) -> str:
        kind = "physical" if self.units.physical else "dimensionless"
        return (f"Snapshot('{self.path}', t = {self._time:.6g}, {self.n} particles, "
                f"{kind} units: {', '.join(self.fields)})")
