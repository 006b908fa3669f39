"""Checks over every rank's particle IDs without gathering them: each ID goes,
point to point, to the rank ``ID mod P``, which looks at its bucket alone."""
from __future__ import annotations

import numpy as np

INT_MAX = np.iinfo(np.int64).max


def first_duplicate(domain, ids: np.ndarray, lo: int) -> tuple[int, int] | None:
    """(the smallest ID that occurs more than once, the smallest global index it
    has) over all ranks, or None; ``ids`` are the rows lo.. of the global order
    (collective: one Alltoall of counts, the IDs point to point, two reductions)."""
    ids = np.ascontiguousarray(ids, dtype=np.int64)
    index = np.arange(lo, lo + ids.size, dtype=np.int64)
    dest = np.mod(ids, domain.size)
    order = np.argsort(dest, kind="stable")
    counts = np.bincount(dest, minlength=domain.size).astype(np.int64)
    recv = domain.alltoall_counts(counts)
    got_ids = domain.send_rows(ids[order], counts, recv)
    got_index = domain.send_rows(index[order], counts, recv)
    o = np.lexsort((got_index, got_ids))
    same = np.flatnonzero(np.diff(got_ids[o]) == 0)
    mine = (got_ids[o][same[0]], got_index[o][same[0]]) if same.size else (INT_MAX, INT_MAX)
    smallest = int(domain.reduce_array(np.array([mine[0]], np.int64), "min")[0])
    if smallest == INT_MAX:
        return None
    at = mine[1] if mine[0] == smallest else INT_MAX
    return smallest, int(domain.reduce_array(np.array([at], np.int64), "min")[0])
