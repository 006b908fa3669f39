"""Checkpoints: everything a run needs to continue to the same bits.

A checkpoint is a snapshot (so analysis tools open it too) plus the group
/Checkpoint with every particle field of the store under its own name and,
as JSON attributes, the scene, the run state (time, step, the time-step
history and the integrator's next-step suggestion), the effects' state (the
integrated gravitational energy) and the output schedule. The run uses no
random numbers after its initial conditions, so there is no RNG state to keep.

Restarting reads the whole particle set on every rank, so a run may continue
on a different number of ranks; the canonical order makes the result the same.
"""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from parsph import __version__
from parsph.errors import RunError
from parsph.io.snapshot import write_slabs, write_snapshot

FORMAT = 1


def checkpoint_name(step: int) -> str:
    return f"checkpoint_{step:08d}.h5"


def write_checkpoint(path: Path, run) -> None:
    """Collective call: snapshot datasets, all store fields and the run state."""
    state = json.dumps(run.checkpoint_state(), sort_keys=True)
    scene = json.dumps(run.scene.source, sort_keys=True)
    fields = {name: run.store[name] for name in run.store.names}

    def extra(f, parallel):
        write_slabs(f, parallel, run.domain, "Checkpoint/fields", fields)
        if f is not None:
            g = f["Checkpoint"]
            g.attrs["format"] = FORMAT
            g.attrs["parsph_version"] = __version__
            g.attrs["state_json"] = state
            g.attrs["scene_json"] = scene

    write_snapshot(path, run, group_extra=extra)


def read_checkpoint(path: str | Path, part: tuple[int, int] = (0, 1)
                    ) -> tuple[dict, dict, dict[str, np.ndarray]]:
    """(scene source, run state, fields) of a checkpoint file; with part = (r, P)
    only the r-th of P equal slabs of the particles (each rank reads its own)."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            if "Checkpoint" not in f:
                raise RunError(f"'{path}' is a snapshot, not a checkpoint (no /Checkpoint group)")
            g = f["Checkpoint"]
            if int(g.attrs["format"]) != FORMAT:
                raise RunError(f"'{path}' has checkpoint format {g.attrs['format']}, "
                               f"this parsph reads format {FORMAT}")
            n = g["fields"]["pos"].shape[0]
            r, size = part
            a, b = r * n // size, (r + 1) * n // size
            fields = {k: g["fields"][k][a:b] for k in g["fields"]}
            return json.loads(g.attrs["scene_json"]), json.loads(g.attrs["state_json"]), fields
    except OSError as exc:
        raise RunError(f"cannot read checkpoint '{path}': {exc}") from None


def prune_checkpoints(folder: Path, keep: int) -> None:
    """Delete all but the newest ``keep`` checkpoints (rank 0 only)."""
    old = sorted(folder.glob("checkpoint_*.h5"))[:-keep] if keep > 0 else []
    for p in old:
        p.unlink(missing_ok=True)
