"""Validation of one scene table: TOML values checked against a parameter dataclass.

Unknown keys name the nearest valid key; wrong types and ranges name the key,
the value and what is allowed.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
import unicodedata
from typing import Any

from parsph.errors import SceneError
from parsph.params import allowed_text, field_type, fields_of


def nearest(key: str, valid) -> str:
    """The 'did you mean' hint of an unknown name: the closest valid one, or all of them."""
    close = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.5)
    if close:
        return f"did you mean '{close[0]}'?"
    return "valid keys: " + ", ".join(sorted(valid))


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _coerce(where: str, value: Any, tp) -> Any:
    """Check ``value`` against the annotation ``tp``; return it in canonical form."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):  # first alternative that accepts the value
        errors = []
        for alt in typing.get_args(tp):
            try:
                return _coerce(where, value, alt)
            except SceneError as exc:
                # the alternative's complaint without its "where = value: " (the value's
                # repr may hold ": " itself)
                errors.append(str(exc).removeprefix(f"{where} = {value!r}: "))
        raise SceneError(f"{where} = {value!r}: " + " or ".join(errors))
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise SceneError(f"{where} = {value!r}: expected a list of {len(args)} "
                             f"{_type_name(args[0])} values")
        return tuple(_coerce(f"{where}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    if tp is bool:
        if not isinstance(value, bool):
            raise SceneError(f"{where} = {value!r}: expected true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{where} = {value!r}: expected an integer")
        if not -2**63 <= value < 2**63:  # the kernels' integers are 64-bit (as TOML's are)
            raise SceneError(f"{where} = {value!r}: expected an integer of at most 63 bits")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{where} = {value!r}: expected a number")
        try:
            number = float(value)
        except OverflowError:  # an integer beyond what a float holds
            number = math.inf
        if not math.isfinite(number):
            raise SceneError(f"{where} = {value!r}: expected a finite number")
        return number
    if tp is str:
        if not isinstance(value, str):
            raise SceneError(f"{where} = {value!r}: expected a string")
        return value
    raise TypeError(f"unsupported parameter type {tp}")


def _check_range(where: str, value: Any, f: dataclasses.Field) -> None:
    m = f.metadata
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        bad = False
        if m.get("choices") is not None and v not in m["choices"]:
            bad = True
        if m.get("min") is not None and not isinstance(v, str):
            bad |= v <= m["min"] if m.get("min_exclusive") else v < m["min"]
        if m.get("max") is not None and not isinstance(v, str):
            bad |= v > m["max"]
        if bad:
            raise SceneError(f"{where} = {value!r}: allowed {allowed_text(f)}")


#: longest file name a scene may give, in UTF-8 bytes: file systems allow 255, and the
#: name may gain suffixes
MAX_NAME_BYTES = 200


def check_file_name(where: str, name: str) -> None:
    """A string that becomes one file or folder name (``run.name``: ``runs/<name>``): not
    empty, not '.' or '..', no path separator (it would write outside ``runs/``), no control
    character (NUL ends a C string, HDF5 refuses it), at most :data:`MAX_NAME_BYTES` bytes."""
    bad = ""
    if name in ("", ".", ".."):
        bad = "must name a folder (not empty, '.' or '..')"
    elif "/" in name or "\\" in name:
        bad = "must be a plain name, without '/' or '\\' (it names a folder inside runs/)"
    elif any(unicodedata.category(c) in ("Cc", "Cs") for c in name):
        bad = "must hold no control characters (such as NUL or a line break)"
    elif len(name.encode("utf-8")) > MAX_NAME_BYTES:
        bad = f"must be at most {MAX_NAME_BYTES} bytes long (it names a folder)"
    if bad:
        shown = repr(name) if len(name) <= 60 else repr(name[:40]) + f"... ({len(name)} chars)"
        raise SceneError(f"{where} = {shown}: {bad}")


def build_params(table: str, cls: type, raw: dict, skip: tuple[str, ...] = ()) -> Any:
    """Validate one TOML table against a parameter dataclass."""
    if not isinstance(raw, dict):
        raise SceneError(f"[{table}] must be a table")
    fields = fields_of(cls)
    values = {}
    for key, value in raw.items():
        if key in skip:
            continue
        if key not in fields:
            raise SceneError(f"unknown key '{key}' in [{table}]: {nearest(key, fields)}")
        where = f"{table}.{key}"
        v = _coerce(where, value, field_type(cls, key))
        _check_range(where, v, fields[key])
        values[key] = v
    return cls(**values)
