"""Argument types and checks of the ``parsph`` command line: counts, comma lists of
counts, and output paths that must be writable before the work starts."""
from __future__ import annotations

import argparse

from parsph.errors import ParsphError


def positive_int(text: str) -> int:
    """An argparse type: an integer of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def check_writable(path: str) -> None:
    """A one-line error now if ``path`` cannot be written or appended to (its folder
    is made): before the work whose result it is to hold, not after it."""
    import os
    from pathlib import Path

    folder = Path(path).resolve().parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ParsphError(f"cannot make the folder of {path}: {e.strerror}") from e
    if Path(path).is_dir() or not os.access(folder, os.W_OK):
        raise ParsphError(f"cannot write to {path}: not a writable file")


def count_list(least: int):
    """An argparse type: a comma list of counts of at least ``least`` (1e4 is allowed)."""
    def parse(text: str) -> list[int]:
        try:
            values = [int(float(x)) for x in text.split(",") if x.strip()]
        except (ValueError, OverflowError):
            raise argparse.ArgumentTypeError(f"not a comma list of numbers: {text!r}") from None
        if not values or min(values) < least:
            raise argparse.ArgumentTypeError(f"needs numbers of at least {least}: {text!r}")
        return values
    return parse
