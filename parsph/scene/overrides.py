"""``--set table.key=value`` overrides applied to a parsed scene document."""
from __future__ import annotations

import copy
import tomllib

from parsph.errors import SceneError


def apply_overrides(raw: dict, sets: list[str]) -> dict:
    """Apply ``table.key=value`` overrides (value in TOML syntax, bare words as strings).

    ``table=off`` removes a table, i.e. switches its effect off."""
    out = copy.deepcopy(raw)
    for item in sets:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected table.key=value or table=off")
        lhs, text = item.split("=", 1)
        lhs = lhs.strip()
        if "." not in lhs:
            if text.strip() != "off":
                raise SceneError(f"--set {item!r}: expected table.key=value or table=off")
            out.pop(lhs, None)
            continue
        table, key = lhs.split(".", 1)
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out.setdefault(table, {})
        if not isinstance(out[table], dict):
            raise SceneError(f"--set {item!r}: [{table}] is not a table")
        out[table][key] = value
    return out
