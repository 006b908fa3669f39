"""Parameter declarations shared by the scene tables.

Each scene table is a frozen dataclass whose fields are declared with
:func:`param`, which records the default, a one-line description, the unit
and the allowed range or choices. :mod:`parsph.scene` validates TOML against
these, and the scene reference in docs/ is generated from them.
"""
from __future__ import annotations

import dataclasses
import typing
from dataclasses import field
from typing import Any


def param(default: Any, doc: str, *, unit: str = "", min: float | None = None,
          max: float | None = None, min_exclusive: bool = False,
          choices: tuple | None = None) -> Any:
    """A dataclass field with validation metadata."""
    meta = {"doc": doc, "unit": unit, "min": min, "max": max,
            "min_exclusive": min_exclusive, "choices": choices}
    if isinstance(default, (list, dict)):
        raise TypeError("use tuples for sequence defaults")
    return field(default=default, metadata=meta)


def fields_of(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


def field_type(cls: type, name: str) -> Any:
    return typing.get_type_hints(cls)[name]


def allowed_text(f: dataclasses.Field) -> str:
    """Human text of what a field allows, for errors and the docs."""
    m = f.metadata
    if m.get("choices"):
        return "one of " + ", ".join(repr(c) for c in m["choices"])
    lo, hi = m.get("min"), m.get("max")
    if lo is not None and hi is not None:
        return f"{'(' if m.get('min_exclusive') else '['}{lo}, {hi}]"
    if lo is not None:
        return f"> {lo}" if m.get("min_exclusive") else f">= {lo}"
    if hi is not None:
        return f"<= {hi}"
    return ""
