"""A scene document written back as TOML (tomllib only reads): tables of keys whose
values are booleans, numbers, strings and lists of them, as scene files hold."""
from __future__ import annotations

import json
import math
import re
from typing import Any

from parsph.errors import SceneError

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def dumps(doc: dict, header: str = "") -> str:
    """The TOML text of ``doc`` (``header``: a first comment line); tomllib reads it
    back to an equal document."""
    lines = [f"# {header}"] if header else []
    plain = {k: v for k, v in doc.items() if not isinstance(v, dict)}
    lines += [f"{_key(k)} = {_value(k, v)}" for k, v in plain.items()]
    for name, table in doc.items():
        if isinstance(table, dict):
            _table(lines, name, table)
    return "\n".join(lines) + "\n"


def _table(lines: list[str], name: str, table: dict) -> None:
    if lines:
        lines.append("")
    lines.append(f"[{name}]")
    for k, v in table.items():
        if not isinstance(v, dict):
            lines.append(f"{_key(k)} = {_value(f'{name}.{k}', v)}")
    for k, v in table.items():
        if isinstance(v, dict):
            _table(lines, f"{name}.{_key(k)}", v)


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _value(where: str, v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(where, x) for x in v) + "]"
    raise SceneError(f"{where} = {v!r}: a scene holds booleans, numbers, strings and lists")
