"""Cubic lattices and lattice balls by particle index: any rows [lo, hi) of the
whole set, with memory O(hi - lo) plus tables of O(n^(2/3)).

A lattice point is its index unravelled (x slowest, z fastest). The lattice
ball is the n points of a cell-centred cubic lattice nearest its centre, in
order of radius: with integer odd coordinates (a, b, c), a point's radius is
sqrt(t) with the integer t = a^2 + b^2 + c^2, so a histogram of t (a table of
O(n^(2/3)) counts) gives the radius rank of every point, and the points of
ranks [lo, hi) are those of a few t, found row by row (ties in t in lattice
order)."""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from parsph.errors import SceneError
from parsph.ics.share import MAX_PARTICLES

#: the largest lattice a generator makes
MAX_LATTICE = MAX_PARTICLES


def lattice_size(n_per_axis: tuple[int, int, int]) -> int:
    """Points of a lattice of n_x * n_y * n_z (an axis of 0 points holds one plane)."""
    total = int(np.prod([max(n, 1) for n in n_per_axis], dtype=object))
    if total > MAX_LATTICE:
        raise SceneError(f"a lattice of {' x '.join(_count(max(n, 1)) for n in n_per_axis)} = "
                         f"{_count(total)} particles is beyond the 1e11 a run can hold (initial.n "
                         "counts points per axis for lattice scenes)")
    return total


def lattice(n_per_axis: tuple[int, int, int], lo, spacing, a: int = 0,
            b: int | None = None) -> np.ndarray:
    """Rows a..b (default: all) of the cell-centred cubic lattice of n_x * n_y * n_z
    points (x slowest varying, z fastest)."""
    shape = tuple(max(n, 1) for n in n_per_axis)
    b = lattice_size(n_per_axis) if b is None else b
    index = np.unravel_index(np.arange(a, b, dtype=np.int64), shape)
    axes = [lo[k] + (np.arange(shape[k]) + 0.5) * spacing[k] if n_per_axis[k] > 0
            else np.zeros(1) for k in range(3)]
    return np.stack([axes[k][index[k]] for k in range(3)], axis=1)


def _count(n: int) -> str:
    """A particle count for a message: exact when short; beyond a float's range
    (a box of width 1e300) by its leading digit and its number of digits."""
    if n < 10**6:
        return str(n)
    return f"{n:.3g}" if n < 10**300 else f"~{str(n)[0]}e{len(str(n)) - 1}"


@lru_cache(maxsize=8)
def _ball_plan(n: int) -> tuple[float, int, np.ndarray]:
    """The lattice of a ball of n points: its points per unit radius ``side``,
    the half-width k (points m + 1/2 for m = -k .. k per axis) and the cumulative
    count of points with a^2 + b^2 + c^2 <= t, for every t up to (2k - 1)^2 (the
    points beyond the odd |a| <= 2k - 1 lie outside that radius)."""
    side = (6.0 * n / math.pi) ** (1.0 / 3.0)
    k = int(math.ceil(side / 2.0)) + 1
    top = (2 * k - 1) ** 2
    squares = np.arange(1, 2 * k, 2, dtype=np.int64) ** 2
    hist = np.zeros(top + 1, np.int64)
    hist[squares] = 2  # +-a
    for _ in range(2):  # add one more coordinate: shift by every a^2 (both signs)
        more = np.zeros_like(hist)
        for s in squares:
            more[s:] += 2 * hist[:top + 1 - s]
        hist = more
    cum = np.cumsum(hist)
    assert cum[-1] >= n, "the lattice of a ball is too small"
    return side, k, cum


def _isqrt(x: np.ndarray) -> np.ndarray:
    """floor(sqrt(x)) of non-negative int64, exactly."""
    r = np.floor(np.sqrt(x.astype(float))).astype(np.int64)
    r -= r * r > x
    return r + ((r + 1) * (r + 1) <= x)


def _ball_rows(n: int, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    """The odd integer coordinates (m, 3) and t of the ball points of radius
    ranks lo..hi: every point with t1 <= t <= t2 (the t of ranks lo and hi - 1),
    row (a, b) by row, sorted by (t, lattice index), ranks counted from t1."""
    _, k, cum = _ball_plan(n)
    t1, t2 = np.searchsorted(cum, [lo, hi - 1], side="right")
    odd = np.arange(-(2 * k - 1), 2 * k, 2, dtype=np.int64)
    A, B = (g.ravel() for g in np.meshgrid(odd, odd, indexing="ij"))
    s = A * A + B * B
    # odd c > 0 with t1 - s <= c^2 <= t2 - s
    below = t1 - s
    c_min = np.where(below <= 1, 1, _isqrt(np.maximum(below - 1, 0)) + 1)
    c_min += 1 - c_min % 2
    c_max = _isqrt(np.maximum(t2 - s, 0))
    c_max -= 1 - c_max % 2
    count = np.maximum((c_max - c_min) // 2 + 1, 0)
    row = np.repeat(np.arange(s.size), count)
    first = np.cumsum(count) - count
    c = c_min[row] + 2 * (np.arange(row.size) - first[row])
    row, c = np.concatenate([row, row]), np.concatenate([c, -c])
    abc = np.stack([A[row], B[row], c], axis=1)
    t = s[row] + c * c
    width = 2 * k + 1
    index = ((abc + 2 * k - 1) // 2) @ np.array([width * width, width, 1])
    order = np.lexsort((index, t))
    start = cum[t1 - 1] if t1 > 0 else 0
    keep = order[lo - start:hi - start]
    return abc[keep], t[keep]


def lattice_ball(n: int, seed: int, lo: int = 0, hi: int | None = None) -> np.ndarray:
    """Rows lo..hi (default: all) of the n points of a cubic lattice nearest its
    centre, in the unit ball, randomly rotated (so no axis is special), sorted by
    radius (ties in lattice order); the outermost point at 1 - 0.5 / n^(1/3)."""
    hi = n if hi is None else hi
    side, k, cum = _ball_plan(n)
    if hi <= lo:
        return np.zeros((0, 3))
    abc, _ = _ball_rows(n, lo, hi)
    g = (np.arange(-k, k + 1) + 0.5) / (side / 2.0)
    pos = g[(abc + 2 * k - 1) // 2]
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    # x' = q x element by element: a matrix product may round a row differently
    # with other rows around it (blocked BLAS kernels)
    pos = pos[:, 0:1] * q[:, 0] + pos[:, 1:2] * q[:, 1] + pos[:, 2:3] * q[:, 2]
    t_last = int(np.searchsorted(cum, n - 1, side="right"))
    return pos * ((1.0 - 0.5 / n ** (1 / 3)) / (math.sqrt(t_last) / side))
