"""The files of a run folder: the check that refuses to mix two runs, the clean-up
that ``--overwrite`` does, and the logs cut back to a restart's checkpoint."""
from __future__ import annotations

import csv
import os
from pathlib import Path

from parsph.errors import RunError

#: what a run writes into its folder (scene.json is written afresh by every run)
RUN_FILES = ("snap_*.h5", "checkpoint_*.h5", "diagnostic_*.h5", "diagnostics.csv",
             "timing.csv", "run_status.json", ".run_status.json.tmp")
#: the logs with a row per step, the step in their first column
STEP_LOGS = ("diagnostics.csv", "timing.csv")


def check_fresh(folder: Path) -> None:
    """A one-line error if ``folder`` already holds a run (refused without --overwrite),
    or if its name cannot be a folder at all."""
    try:
        held = any(folder.glob("snap_*.h5")) or (folder / "diagnostics.csv").exists()
    except OSError as exc:  # a name too long for the file system, say
        raise RunError(f"cannot use the output folder '{folder}': {exc.strerror}") from None
    if held:
        raise RunError(f"the output folder '{folder}' already holds a run: choose another "
                       "--out, or pass --overwrite to replace it")


def clear_run(folder: Path) -> None:
    """Remove an earlier run's outputs from ``folder`` before a new run writes there:
    snapshots of the old run numbered past the new run's last would otherwise stay
    beside the new ones and read as one run. Other files are left alone."""
    for pattern in RUN_FILES:
        for path in folder.glob(pattern):
            try:
                path.unlink()
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise RunError(f"--overwrite: cannot remove '{path}' of the earlier run: "
                               f"{exc.strerror}") from None


def trim_logs(folder: Path, step: int) -> None:
    """Drop the rows after ``step`` from the per-step logs: a restart from the
    checkpoint of that step writes those steps again (a run stopped by Ctrl-C or
    killed after its last checkpoint had logged them already)."""
    for name in STEP_LOGS:
        path = folder / name
        if not path.exists():
            continue
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        width = len(rows[0]) if rows else 0
        # a row cut short (a killed run's last line) goes too
        kept = rows[:1] + [r for r in rows[1:] if len(r) == width and _step_of(r) <= step]
        if len(kept) == len(rows):
            continue
        tmp = path.with_name(f".{name}.tmp")
        with open(tmp, "w", newline="") as f:
            csv.writer(f).writerows(kept)
        os.replace(tmp, path)


def _step_of(row: list[str]) -> float:
    try:
        return float(row[0])
    except ValueError:  # not a step number: a damaged line
        return float("inf")
