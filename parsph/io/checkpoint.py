"""Checkpoints: everything a run needs to continue to the same bits.

A checkpoint is a snapshot (so analysis tools open it too) plus the group
/Checkpoint with every particle field of the store under its own name and,
as JSON attributes, the scene, the run state (time, step, the time-step
history and the integrator's next-step suggestion), the effects' state (the
integrated gravitational energy) and the output schedule. The run uses no
random numbers after its initial conditions, so there is no RNG state to keep.

Restarting reads the whole particle set on every rank, so a run may continue
on a different number of ranks; the canonical order makes the result the same.

Each field carries a checksum of its bytes (attribute ``checksum``), checked
at restart: HDF5 checks no data, and damaged positions would otherwise run on.
Ranks write and read their own slabs, so the checksum is a sum over words,
each rank's part computed alone and the parts added (see :func:`field_sums`).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from parsph import __version__
from parsph.errors import H5_ERRORS, RunError, h5_why
from parsph.io.snapshot import write_slabs, write_snapshot

if TYPE_CHECKING:
    from parsph.parallel import Domain

FORMAT = 1
#: the sums of field_sums are modulo 2^64 (numpy's uint64 arithmetic wraps)
MOD = 1 << 64
#: rows per block of field_sums
SUM_ROWS = 1 << 16


def checkpoint_name(step: int) -> str:
    return f"checkpoint_{step:08d}.h5"


def write_checkpoint(path: Path, run) -> None:
    """Collective call: snapshot datasets, all store fields and the run state."""
    state = json.dumps(run.checkpoint_state(), sort_keys=True)
    scene = json.dumps(run.scene.source, sort_keys=True)
    fields = {name: run.store[name] for name in run.store.names}
    dom = run.domain
    first = dom.owned_offset()  # where this rank's rows go in the file (as write_slabs)
    sums = _total_sums(dom, {k: field_sums(v[dom.owned], first) for k, v in fields.items()})

    def extra(f, parallel):
        write_slabs(f, parallel, run.domain, "Checkpoint/fields", fields,
                    lambda name: {"checksum": np.array(sums[name], np.uint64)})
        if f is not None:
            g = f["Checkpoint"]
            g.attrs["format"] = FORMAT
            g.attrs["parsph_version"] = __version__
            g.attrs["state_json"] = state
            g.attrs["scene_json"] = scene

    write_snapshot(path, run, group_extra=extra)


def read_checkpoint(path: str | Path, part: tuple[int, int] = (0, 1),
                    domain: "Domain | None" = None) -> tuple[dict, dict, dict[str, np.ndarray]]:
    """(scene source, run state, fields) of a checkpoint file; with part = (r, P)
    only the r-th of P equal slabs of the particles (each rank reads its own).
    With ``domain`` (collective: rank r of P reads part (r, P)) every rank raises
    the lowest failing rank's error; the checksums are checked when the parts
    make the whole file (one part, or a domain)."""
    path = Path(path)
    if domain is not None:
        part = (domain.rank, domain.size)
    error, out, sums = None, None, {}
    try:
        out, sums = _read(path, part)
    except RunError as exc:
        error = str(exc)
    if domain is not None:
        error = next((e for e in domain.allgather(error) if e is not None), None)
    if error is not None:
        raise RunError(error)
    if domain is not None or part[1] == 1:
        totals = _total_sums(domain, {k: v[0] for k, v in sums.items()})
        bad = sorted(k for k, (_, stored) in sums.items()
                     if stored is not None and totals[k] != stored)
        if bad:
            raise RunError(f"cannot read checkpoint '{path}': the file is damaged (checksum "
                           f"mismatch in field{'s' * (len(bad) > 1)} {', '.join(bad)})")
    return out


def _read(path: Path, part: tuple[int, int]) -> tuple[tuple, dict]:
    """The checkpoint's part (as read_checkpoint) and per field (the sums of the part
    read, the stored checksum or None in a checkpoint written without)."""
    if path.is_dir():
        newest = sorted(path.glob("checkpoint_*.h5"))[-1:]
        hint = f": its newest checkpoint is {newest[0]}" if newest else ""
        raise RunError(f"'{path}' is a folder, not a checkpoint file{hint}")
    if not path.exists():
        raise RunError(f"cannot read checkpoint '{path}': no such file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:  # not HDF5, or cut short: HDF5's own words say which
        raise RunError(f"cannot read checkpoint '{path}': {exc}") from None
    try:
        with f:
            if "Checkpoint" not in f:
                raise RunError(f"'{path}' is a snapshot, not a checkpoint (no /Checkpoint group)")
            g = f["Checkpoint"]
            if int(g.attrs["format"]) != FORMAT:
                raise RunError(f"'{path}' has checkpoint format {g.attrs['format']}, "
                               f"this parsph reads format {FORMAT}")
            n = g["fields"]["pos"].shape[0]
            r, size = part
            a, b = r * n // size, (r + 1) * n // size
            fields, sums = {}, {}
            for k, d in g["fields"].items():
                fields[k] = d[a:b]
                stored = d.attrs.get("checksum")
                sums[k] = (field_sums(fields[k], a),
                           None if stored is None else tuple(int(x) for x in stored))
            scene, state = json.loads(g.attrs["scene_json"]), json.loads(g.attrs["state_json"])
            return (scene, state, fields), sums
    except H5_ERRORS as exc:  # metadata read after the open: only damage explains it
        raise RunError(f"cannot read checkpoint '{path}': the file is damaged "
                       f"({h5_why(exc)})") from None


def field_sums(rows: np.ndarray, first: int) -> tuple[int, int]:
    """A checksum of rows first.. of a field, additive over slabs: its bytes as
    little-endian 64-bit words w_i (each row padded to whole words), i their
    index in the whole field; (sum of w_i, sum of (i + 1) w_i), modulo 2^64. A
    changed word always changes the first sum; words moved almost always the second."""
    rows = np.ascontiguousarray(rows, dtype=rows.dtype.newbyteorder("<"))
    if not rows.size:
        return 0, 0
    row_bytes = rows.nbytes // rows.shape[0]
    width = -(-row_bytes // 8)
    s1 = s2 = 0
    for a in range(0, rows.shape[0], SUM_ROWS):  # in blocks: a few MB of temporaries
        raw = rows[a:a + SUM_ROWS].view(np.uint8).reshape(-1, row_bytes)
        if width * 8 != row_bytes:
            raw = np.pad(raw, ((0, 0), (0, width * 8 - row_bytes)))
        words = raw.view("<u8").ravel()
        i0 = (first + a) * width + 1
        s1 += int(words.sum(dtype=np.uint64))
        s2 += int((words * np.arange(i0, i0 + words.size, dtype=np.uint64)).sum(dtype=np.uint64))
    return s1 % MOD, s2 % MOD


def _total_sums(domain: "Domain | None", sums: dict[str, tuple[int, int]]
                ) -> dict[str, tuple[int, int]]:
    """Every rank's field_sums added (collective when a domain is given)."""
    parts = domain.allgather(sums) if domain is not None else [sums]
    return {k: (sum(p[k][0] for p in parts) % MOD, sum(p[k][1] for p in parts) % MOD)
            for k in sums}


def prune_checkpoints(folder: Path, keep: int) -> None:
    """Delete all but the newest ``keep`` checkpoints (rank 0 only)."""
    old = sorted(folder.glob("checkpoint_*.h5"))[:-keep] if keep > 0 else []
    for p in old:
        p.unlink(missing_ok=True)
