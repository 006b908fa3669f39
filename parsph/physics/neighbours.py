"""The neighbour lists of an evaluation along the tree: filtered from the pairs the
k-th-neighbour search kept (one rank, see parsph.tree.kept_pairs), or searched
afresh; and the check that a kernel support fits the periodic box."""
from __future__ import annotations

import numpy as np

from parsph.tree.groups import ALL_ROWS

#: the neighbour lists' entries: rows of one rank (own and ghosts) fit 32 bits, and
#: half the bytes of int64 is what the lists' filter and every pair loop stream
LIST_INDEX = np.int32

#: evaluations without kept pairs after one whose h grew past their reach
KEEP_PAUSE = 8


def neighbour_lists(ctx, h: np.ndarray, support: float, spread: float,
                    rows: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists (off, idx) of the own rows ``rows`` (0-based; None: all) along the
    tree: every j with r_ij < support ((h_i + h_j) / 2 + spread |h_i - h_j| / 2), in
    canonical order."""
    from parsph.tree.neighbour_lists import (compact_lists, group_neighbour_lists,
                                             group_neighbour_lists_threaded)

    s, tree = ctx.store, ctx.tree
    lo, hi = ctx.lo, ctx.hi
    mask = ALL_ROWS
    if rows is not None:
        mask = np.zeros(hi - lo, np.uint8)
        mask[rows] = 1
    off = np.empty(hi - lo + 1, np.int64)
    if ctx.nbr_buffer is None or ctx.nbr_buffer.size < 16 * (hi - lo):
        ctx.nbr_buffer = np.empty(max(64 * (hi - lo), 64), LIST_INDEX)
    kept, ctx.kept = ctx.kept, None
    if kept is not None:
        m = _lists_from_kept(ctx, kept, h, support, spread, mask, off)
        if m >= 0:
            return (off, ctx.nbr_buffer[:m]) if rows is None else \
                compact_lists(off, ctx.nbr_buffer, rows)
    tree.set_hmax(h)
    while True:
        m = ctx.run_kernel(group_neighbour_lists, group_neighbour_lists_threaded, s["pos"], h,
                           lo, hi, support, tree.start, tree.end, tree.next, tree.leaf,
                           tree.box_lo, tree.box_hi, tree.hmax, ctx.period, off,
                           ctx.nbr_buffer, ctx.cand_buffer, mask, spread)
        if m >= 0:
            break
        if m == -1:
            ctx.nbr_buffer = np.empty(2 * ctx.nbr_buffer.size, LIST_INDEX)
        else:
            ctx.grow_candidates()
    if rows is not None:  # block steps, or unsettled h: the lists of those rows alone
        return compact_lists(off, ctx.nbr_buffer, rows)
    return off, ctx.nbr_buffer[:m]


def _lists_from_kept(ctx, kept, h, support, spread, mask, off) -> int:
    """The lists filtered from the k-th search's kept pairs into off and
    ctx.nbr_buffer: their entry count, or -1 when some h grew past the kept reach
    (keeping then pauses for a few evaluations: it would not pay)."""
    from parsph.tree.kept_pairs import lists_from_kept, lists_from_kept_threaded

    lo, hi = ctx.lo, ctx.hi
    if not kept.serves(h[lo:hi]):
        ctx.kept_pause = KEEP_PAUSE
        return -1
    while True:
        m = ctx.run_kernel(lists_from_kept, lists_from_kept_threaded, h, lo, hi, 0.5 * support,
                           spread, kept.kstart, kept.kend, kept.kidx, kept.kd2, off,
                           ctx.nbr_buffer, mask)
        if m >= 0:
            return m
        ctx.nbr_buffer = np.empty(2 * ctx.nbr_buffer.size, LIST_INDEX)


def check_support(scene, period, reach: float) -> None:
    from parsph.errors import RunError

    for k in range(3):
        if period[k] > 0 and reach > 0.5 * period[k]:
            raise RunError(f"a kernel support ({reach:.4g}) exceeds half the periodic box along "
                           f"axis {k} ({period[k]:.4g}): use more particles or fewer neighbours")
