"""The history of ``parsph bench`` figures: one JSON line per run, with the machine
score measured in the run's own process (``parsph bench CASE --history FILE``, or
``tools/bench_history.py add RESULT.json``; the project keeps its own in
docs/bench/history.jsonl).

A line keeps the date, the commit, the case, the particles and ranks, the updates
per second, the machine score and their ratio: the ratio is the figure to compare
across days, the raw rate moves with the machine.
"""
from __future__ import annotations

import datetime
import json
import subprocess
from pathlib import Path

from parsph.errors import ParsphError


def commit_of(folder: Path) -> str:
    """The short commit of the checkout holding ``folder``, or "unknown"."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=folder, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def record(result: dict, commit: str | None = None) -> dict:
    """The history line of one single-case ``parsph bench`` result."""
    if "machine_score" not in result or "updates_per_second" not in result:
        raise ParsphError("not a `parsph bench CASE` result with a machine score (the block, "
                          "sizes, volume, scaling and snapshot benches are not kept here)")
    if commit is None:
        commit = commit_of(Path(__file__).resolve().parent)
    sets = {"sets": result["sets"]} if result.get("sets") else {}
    return {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
            "commit": commit, "case": result["case"], **sets,
            "particles": result["particles"], "ranks": result["ranks"],
            "updates_per_second": round(result["updates_per_second"]),
            "machine_score": round(result["machine_score"]["score"], 3),
            "updates_per_second_per_score": round(result["updates_per_second_per_score"])}


def append(path: str | Path, results: list[dict]) -> int:
    """Append the history lines of ``results`` to ``path`` (made if missing)."""
    lines = [record(r) for r in results]
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("a") as f:
            for line in lines:
                f.write(json.dumps(line) + "\n")
    except OSError as e:
        raise ParsphError(f"cannot append to the bench history {path}: {e.strerror}") from e
    return len(lines)


def read(path: str | Path) -> list[dict]:
    """The lines of a history file ([] if there is none)."""
    path = Path(path)
    if not path.exists():
        return []
    rows = []
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as e:
                raise ParsphError(f"{path}, line {k}: not a history line ({e.msg})") from e
    return rows


def label(row: dict) -> str:
    """A history line's case with the overrides it ran with (a series of its own)."""
    return " ".join([row["case"], *row.get("sets", ())])
