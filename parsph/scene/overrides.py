"""``--set table.key=value`` overrides applied to a parsed scene document, the
one rule both ``--set`` and :class:`parsph.Scene` follow to change a key, and the TOML
parsing both scene files and ``--set`` values go through."""
from __future__ import annotations

import copy
import re
import sys
import tomllib
from typing import Any

from parsph.errors import SceneError

#: deepest nesting of arrays and tables a document may hold: a scene needs 3 (document,
#: table, list); far deeper documents would exhaust the stack of tomllib, copy and repr
MAX_DEPTH = 32


def apply_overrides(raw: dict, sets: list[str]) -> dict:
    """Apply ``table.key=value`` overrides (value in TOML syntax, bare words as strings).

    ``table=off`` removes a table, i.e. switches its effect off."""
    out = copy.deepcopy(raw)
    for item in sets:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected table.key=value or table=off")
        lhs, text = item.split("=", 1)
        try:
            # the value alone, not the whole item: a refused one may be thousands of characters
            value = parse_toml(f"v = {text}", f"--set {lhs.strip()}")["v"]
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
        from parsph.scene.tables import TABLES  # plug-in effects add theirs at import
        from parsph.scene.validate import nearest

        known = tuple(TABLES) + ("initial",)
        if lhs not in known:  # a typo would switch nothing off, silently
            raise SceneError(f"{where}: unknown table [{lhs}]: {nearest(lhs, known)}")
        raw.pop(lhs, None)
        return
    table, key = lhs.split(".", 1)
    raw.setdefault(table, {})
    if not isinstance(raw[table], dict):
        raise SceneError(f"{where}: [{table}] is not a table")
    raw[table][key] = value


def parse_toml(text: str, where: str) -> dict:
    """``tomllib.loads(text)``, with the documents tomllib fails on without a
    TOMLDecodeError (too deeply nested, integers too long for Python to read) and those
    nested deeper than :data:`MAX_DEPTH` refused as SceneError naming ``where``. Invalid
    TOML still raises TOMLDecodeError: the callers word that themselves."""
    try:
        doc = tomllib.loads(text)
    except RecursionError:
        raise SceneError(f"{where}: nested too deeply (at most {MAX_DEPTH} levels of arrays "
                         "and tables)") from None
    except ValueError as exc:
        if isinstance(exc, tomllib.TOMLDecodeError):
            raise
        # tomllib's only other ValueError: int() refuses integers of more digits than
        # sys.get_int_max_str_digits(), far beyond any scene value
        digits = sys.get_int_max_str_digits()
        long = re.search(rf"[0-9][0-9_]{{{digits},}}", text)
        lines = "\n" in text  # a file, not one --set value
        line = f" line {text.count(chr(10), 0, long.start()) + 1}" if long and lines else ""
        raise SceneError(f"{where}{line}: an integer of more than {digits} digits; expected "
                         "an integer of at most 63 bits or a finite number") from None
    if _depth(doc) > MAX_DEPTH:
        raise SceneError(f"{where}: nested too deeply (at most {MAX_DEPTH} levels of arrays "
                         "and tables)")
    return doc


def _depth(value) -> int:
    """Levels of lists and dicts in ``value``, counted without recursion (the point is to
    refuse what recursion could not walk)."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        v, level = stack.pop()
        if isinstance(v, dict):
            v = list(v.values())
        if isinstance(v, list):
            deepest = max(deepest, level + 1)
            if level < MAX_DEPTH:
                stack.extend((x, level + 1) for x in v)
    return deepest
