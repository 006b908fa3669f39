"""``parsph.Scene``: a scene to change key by key, with the names and checks of
``--set``, validated after every change and written back to TOML."""
from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from parsph.errors import SceneError

if TYPE_CHECKING:
    from parsph.scene.model import Scene as FrozenScene


def _plain(where: str, value: Any) -> Any:
    """A Python value as a TOML one: numpy scalars as numbers, tuples and arrays as lists."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_plain(where, v) for v in list(value)]
    if isinstance(value, (bool, int, float, str)):
        return value
    raise SceneError(f"{where} = {value!r}: expected a number, a string, true/false or a list")


class Scene:
    """A scene: a catalogue name or a TOML file, changed with the keys of ``--set``.

    ``Scene("sod")``, ``Scene("my_scene.toml")``, or ``Scene.from_dict(doc)``;
    ``sets`` are applied at once (``{"viscosity.alpha": 0.5, "gravity": "off"}``).
    Every change is validated on the spot and a bad one raises the
    :class:`~parsph.errors.SceneError` that ``parsph check`` prints, leaving the
    scene as it was."""

    def __init__(self, source: str | Path = "default",
                 sets: Mapping[str, Any] | None = None) -> None:
        from parsph.scene import read_toml, resolve, scene_description

        if not isinstance(source, (str, Path)):  # a validated scene, a dict, a number
            raise SceneError(f"Scene(source): a catalogue name or a TOML file's path, not a "
                             f"{type(source).__name__} (a parsed document: Scene.from_dict)")
        path = resolve(str(source))
        self._doc: dict = {}
        self.description: str = scene_description(path)
        self._model = None
        self._replace(read_toml(path))
        if sets:
            self.update(sets)

    @classmethod
    def from_dict(cls, doc: Mapping, description: str = "") -> "Scene":
        """A scene from a parsed document (tables as dicts), validated."""
        scene = cls.__new__(cls)
        scene._doc, scene._model, scene.description = {}, None, description
        if not isinstance(doc, Mapping):
            raise SceneError(f"a scene document is a mapping of tables, not {type(doc).__name__}")
        scene._replace(copy.deepcopy(dict(doc)))
        return scene

    def _replace(self, doc: dict) -> None:
        """Validate ``doc`` and make it this scene's (only if valid)."""
        from parsph.scene import build_scene

        model = build_scene(doc)
        self._doc, self._model = doc, model

    # ---- changes ---------------------------------------------------------
    def set(self, key: str, value: Any) -> "Scene":
        """Set ``table.key`` (as ``--set table.key=value``); ``set("table", "off")``
        removes the table. Returns the scene, so that changes chain."""
        return self.update({key: value})

    def update(self, sets: Mapping[str, Any]) -> "Scene":
        """Several changes validated together (for keys that only make sense as a
        pair, such as ``units.mass`` and ``units.length``)."""
        from parsph.scene.overrides import set_key

        if not isinstance(sets, Mapping):
            raise SceneError(f"changes are a mapping {{'table.key': value}}, not {sets!r}")
        doc = copy.deepcopy(self._doc)
        for key, value in sets.items():
            where = f"{key} = {value!r}"
            if not isinstance(key, str):
                raise SceneError(f"{where}: a key is a string 'table.key'")
            set_key(doc, key, _plain(key, value), where)
        self._replace(doc)
        return self

    def off(self, table: str) -> "Scene":
        """Remove ``[table]``: switch its effect off (as ``--set table=off``)."""
        return self.set(table, "off")

    def __setitem__(self, key: str, value: Any) -> None:
        self.set(key, value)

    # ---- reading ---------------------------------------------------------
    def __contains__(self, key: object) -> bool:
        """Whether scene[key] has a value (its table is on and names the key)."""
        try:
            self[key]
        except SceneError:
            return False
        return True

    def __iter__(self):
        raise TypeError("a Scene is not iterable: read a value with scene['table.key'], "
                        "and see scene.toml() for the whole scene")

    def __getitem__(self, key: str) -> Any:
        """The value ``table.key`` runs with (the default where the file has none)."""
        from parsph.scene import ALL_TABLES
        from parsph.scene.validate import nearest

        if not isinstance(key, str):
            raise SceneError(f"{key!r}: a scene's value is read by a 'table.key' string, e.g. "
                             "scene['run.t_end']")
        table, dot, name = key.partition(".")
        if not dot:
            raise SceneError(f"'{key}': expected table.key, e.g. 'run.t_end'")
        if table == "initial" and name == "kind":
            return self._model.initial_kind
        known = ALL_TABLES + tuple(self._model.extra)
        if table not in known:
            raise SceneError(f"unknown table [{table}]: {nearest(table, known)}")
        params = self._model.extra.get(table) or getattr(self._model, table, None)
        if params is None:
            raise SceneError(f"[{table}] is off in scene '{self.name}'")
        if not hasattr(params, name):
            fields = [f.name for f in dataclasses.fields(params)]
            raise SceneError(f"unknown key '{name}' in [{table}]: {nearest(name, fields)}")
        return getattr(params, name)

    @property
    def name(self) -> str:
        """``run.name``: the default output folder is ``runs/<name>``."""
        return self._model.run.name

    def validate(self) -> "FrozenScene":
        """The validated, frozen scene the engine runs (:class:`parsph.scene.Scene`)."""
        return self._model

    def to_dict(self) -> dict:
        """A copy of the scene document, tables as dicts."""
        return copy.deepcopy(self._doc)

    def toml(self) -> str:
        """The scene as TOML text (its description as the first comment line)."""
        from parsph.scene.toml_out import dumps

        return dumps(self._doc, self.description)

    def write(self, path: str | Path) -> Path:
        """Write the scene to a TOML file that ``parsph run`` and ``Scene`` read back."""
        path = Path(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(self.toml())
        except OSError as exc:
            raise SceneError(f"cannot write scene '{path}': {exc.strerror}") from None
        return path

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scene) and self._doc == other._doc

    def __repr__(self) -> str:
        tables = ", ".join(self._doc)
        return f"Scene('{self.name}', initial '{self._model.initial_kind}': [{tables}])"
