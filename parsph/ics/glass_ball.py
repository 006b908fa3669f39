"""A uniform ball cut from a stored glass cube: the n points nearest the cube's
centre, in order of radius (ties in the file's order), scaled into the unit
ball. Any rows of it are made without the whole cube in memory: a first pass
over the file (in fixed chunks) counts the points in thin radius bins, which
locates the bins holding the wanted radius ranks; a second pass collects only
the points of those bins, and sorting them gives the rows, bit for bit those
of the whole ball sorted at once."""
from __future__ import annotations

import math

import numpy as np

from parsph.ics.glass import GlassRequest, glass
from parsph.ics.share import CHUNK

#: radius bins of the counting pass (a few thousand points each at 10^8)
BINS = 1 << 16
#: the largest radius of a point of the unit cube centred at 0
R_CUBE = math.sqrt(0.75)


def glass_ball_request(n_target: int, seed: int) -> GlassRequest:
    """The glass cube a ball of n_target points is cut from (10% to spare)."""
    return GlassRequest(int(math.ceil(n_target * 6.0 / math.pi * 1.1)), seed=seed)


def _chunks(req: GlassRequest):
    """(first index, points - 0.5, radii, bins) of the glass cube, chunk by chunk."""
    for a in range(0, req.n, CHUNK):
        pos = glass(req.n, req.n_neigh, req.seed, a, min(a + CHUNK, req.n)) - 0.5
        r = np.linalg.norm(pos, axis=1)
        yield a, pos, r, np.minimum((r * (BINS / R_CUBE)).astype(np.int64), BINS - 1)


def glass_ball(n_target: int, seed: int, lo: int = 0, hi: int | None = None) -> np.ndarray:
    """Rows lo..hi (default: all) of the n_target points of the stored glass inside
    the unit ball, sorted by radius (see :mod:`parsph.ics.glass_ball`)."""
    hi = n_target if hi is None else hi
    if hi <= lo:
        return np.empty((0, 3))
    req = glass_ball_request(n_target, seed)
    counts = np.zeros(BINS, np.int64)
    for _, _, _, b in _chunks(req):
        counts += np.bincount(b, minlength=BINS)
    cum = np.cumsum(counts)
    first, last, outer = (int(np.searchsorted(cum, k, side="right")) for k in
                          (lo, hi - 1, n_target - 1))
    keep_idx, keep_pos, keep_r = [], [], []
    for a, pos, r, b in _chunks(req):
        sel = np.flatnonzero(((b >= first) & (b <= last)) | (b == outer))
        keep_idx.append(a + sel)
        keep_pos.append(pos[sel])
        keep_r.append(r[sel])
    idx, pos, r = (np.concatenate(x) for x in (keep_idx, keep_pos, keep_r))
    order = np.lexsort((idx, r))  # by radius, ties in file order (a stable sort)
    idx, pos, r = idx[order], pos[order], r[order]
    bins = np.minimum((r * (BINS / R_CUBE)).astype(np.int64), BINS - 1)
    below = lambda b: int(cum[b - 1]) if b > 0 else 0  # noqa: E731 (points in lower bins)
    in_range = (bins >= first) & (bins <= last)
    rows = pos[in_range][lo - below(first):hi - below(first)]
    r_outer = r[bins == outer][n_target - 1 - below(outer)]
    return rows / r_outer * (1.0 - 0.5 / n_target ** (1 / 3))
