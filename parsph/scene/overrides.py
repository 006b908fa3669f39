"""``--set table.key=value`` overrides applied to a parsed scene document, and the
one rule both ``--set`` and :class:`parsph.Scene` follow to change a key."""
from __future__ import annotations

import copy
import tomllib
from typing import Any

from parsph.errors import SceneError


def apply_overrides(raw: dict, sets: list[str]) -> dict:
    """Apply ``table.key=value`` overrides (value in TOML syntax, bare words as strings).

    ``table=off`` removes a table, i.e. switches its effect off."""
    out = copy.deepcopy(raw)
    for item in sets:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected table.key=value or table=off")
        lhs, text = item.split("=", 1)
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        set_key(out, lhs, value, f"--set {item!r}")
    return out


def set_key(raw: dict, lhs: str, value: Any, where: str) -> None:
    """Set ``table.key`` of the document ``raw`` to ``value`` in place; ``table`` with
    the value ``"off"`` removes the table. ``where`` names the change in errors."""
    lhs = lhs.strip()
    if "." not in lhs:
        if value != "off":
            raise SceneError(f"{where}: expected table.key=value or table=off")
        raw.pop(lhs, None)
        return
    table, key = lhs.split(".", 1)
    raw.setdefault(table, {})
    if not isinstance(raw[table], dict):
        raise SceneError(f"{where}: [{table}] is not a table")
    raw[table][key] = value
