"""``parsph.load`` of a run folder: its snapshots in time order, its diagnostics as
a time series with units, the scene as run and how the run ended."""
from __future__ import annotations

import json
import operator
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

import numpy as np

from parsph.api.snapshot import Snapshot
from parsph.errors import ParsphError

if TYPE_CHECKING:
    from unyt import UnitRegistry, unyt_array

    from parsph.api.scene import Scene
    from parsph.units import Units

#: diagnostics.csv columns -> (length, mass, time) exponents; "wall" is in seconds
COLUMN_DIMS = {"t": (0, 0, 1), "dt": (0, 0, 1), "rho_max": (-3, 1, 0), "h_min": (1, 0, 0),
               **{c: (2, 1, -2) for c in ("E_kin", "E_therm", "E_tot", "E_pot", "E_pot_int",
                                          "E_tot_int", "E_rad", "E_tot_rad")},
               **{c: (1, 1, -1) for c in ("px", "py", "pz")},
               **{c: (2, 1, -1) for c in ("Lx", "Ly", "Lz")}}


class TimeSeries:
    """The diagnostics of a run, one row per step: ``series["E_tot"]`` is a unyt
    array in code units, ``series.columns`` names them all."""

    def __init__(self, path: Path, registry: "UnitRegistry") -> None:
        self.path = path
        try:
            self._table = np.genfromtxt(path, delimiter=",", names=True)
        except (OSError, ValueError) as exc:
            raise ParsphError(f"cannot read diagnostics '{path}': {exc}") from None
        if self._table.dtype.names is None:
            raise ParsphError(f"'{path}' has no header row: not parsph diagnostics")
        self._table = np.atleast_1d(self._table)
        self._registry = registry
        #: the column names, as in diagnostics.csv
        self.columns: tuple[str, ...] = tuple(self._table.dtype.names)

    def __getitem__(self, name: str) -> "unyt_array":
        """One column as a unyt array (``wall`` in seconds, ``step`` a count)."""
        from unyt import unyt_array

        from parsph.scene.validate import nearest
        from parsph.units import code_unit

        if not isinstance(name, str) or name not in self.columns:
            name = str(name)
            hint = nearest(name, self.columns).replace("valid keys:", "its columns are")
            raise ParsphError(f"no column '{name}' in '{self.path}': {hint}")
        unit = "s" if name == "wall" else code_unit(COLUMN_DIMS.get(name, (0, 0, 0)))
        return unyt_array(self._table[name], unit, registry=self._registry)

    def __len__(self) -> int:
        return int(self._table.shape[0])

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __iter__(self) -> Iterator[str]:
        """The column names (as a mapping's keys; ``len`` counts the rows)."""
        return iter(self.columns)

    def __repr__(self) -> str:
        return f"TimeSeries('{self.path}', {len(self)} rows: {', '.join(self.columns)})"


class RunFolder:
    """A run folder (``runs/NAME``): ``folder.snapshots`` in time order (also
    ``folder[i]``, ``len(folder)``, iteration), ``folder.times``,
    ``folder.diagnostics`` (a :class:`TimeSeries`), ``folder.scene`` (as run) and
    ``folder.status`` (how the run ended)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            raise ParsphError(f"'{path}' is a file, not a run folder" if self.path.exists()
                              else f"'{path}' does not exist")
        #: the snapshot files, in time (file number) order
        self.files: list[Path] = sorted(self.path.glob("snap_*.h5"))
        if not self.files and not (self.path / "diagnostics.csv").is_file():
            raise ParsphError(f"'{path}' holds no snapshots (snap_*.h5) and no "
                              "diagnostics.csv: is it a parsph run folder?")

    @cached_property
    def snapshots(self) -> list[Snapshot]:
        """Every snapshot of the run (fields are read when first asked for)."""
        return [Snapshot(p) for p in self.files]

    def __getitem__(self, i: int | slice) -> Snapshot | list[Snapshot]:
        if isinstance(i, slice):
            return self.snapshots[i]
        n = len(self.files)
        try:  # an int or a numpy integer (np.argmin of the times, say); a bool is not one
            k = None if isinstance(i, bool) else operator.index(i)
        except TypeError:
            k = None
        if k is None:
            raise ParsphError(f"a snapshot of '{self.path}' is picked by its number (0..{n - 1}"
                              f", or -1 for the last), not {i!r}")
        if not -n <= k < n:
            raise ParsphError(f"snapshot {k} out of range: '{self.path}' has {n}"
                              + (f" (0..{n - 1})" if n else ""))
        return self.snapshots[k]

    def __len__(self) -> int:
        return len(self.files)

    def __iter__(self) -> Iterator[Snapshot]:
        return iter(self.snapshots)

    @property
    def times(self) -> "unyt_array":
        """The snapshots' times (a unyt array in code_time)."""
        from unyt import unyt_array

        return unyt_array([s.time.v for s in self.snapshots], "code_time",
                          registry=self.registry)

    @cached_property
    def units(self) -> "Units":
        """The run's code units (:class:`parsph.units.Units`)."""
        if self.files:
            return self.snapshots[0].units
        from parsph.units import Units

        return Units.from_scene(self.scene.validate().units)

    @cached_property
    def registry(self) -> "UnitRegistry":
        """The unyt registry of the run's code units."""
        return self.snapshots[0].registry if self.files else self.units.unit_registry()

    @cached_property
    def diagnostics(self) -> TimeSeries:
        """diagnostics.csv: energies, momenta, rho_max, h_min and wall time per step."""
        path = self.path / "diagnostics.csv"
        if not path.is_file():
            raise ParsphError(f"no diagnostics.csv in '{self.path}'")
        return TimeSeries(path, self.registry)

    @cached_property
    def scene(self) -> "Scene":
        """The scene as run (scene.json, or the first snapshot's) as a :class:`parsph.Scene`."""
        from parsph.api.scene import Scene

        path = self.path / "scene.json"
        if path.is_file():
            try:
                return Scene.from_dict(json.loads(path.read_text()))
            except json.JSONDecodeError as exc:
                raise ParsphError(f"'{path}' is not valid JSON ({exc})") from None
        if not self.files:
            raise ParsphError(f"no scene.json and no snapshot in '{self.path}'")
        return self.snapshots[0].scene

    @property
    def status(self) -> dict | None:
        """run_status.json (why the run stopped, t, step, checkpoint), or None."""
        path = self.path / "run_status.json"
        return json.loads(path.read_text()) if path.is_file() else None

    def __repr__(self) -> str:
        return f"RunFolder('{self.path}', {len(self)} snapshots)"


def load(path: str | Path) -> Snapshot | RunFolder:
    """A snapshot file as a :class:`Snapshot`, a run folder as a :class:`RunFolder`."""
    if not isinstance(path, (str, Path)):
        raise ParsphError(f"load(path): the path of a snapshot or a run folder, not "
                          f"{type(path).__name__}")
    p = Path(path)
    if p.is_dir():
        return RunFolder(p)
    if not p.exists():
        raise ParsphError(f"'{path}' does not exist")
    return Snapshot(p)
