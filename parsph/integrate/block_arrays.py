"""The block-step integrator's per-substep array updates as numba loops: numpy's
fancy-index kicks and whole-array predictions allocated temporaries every
substep, 0.3 ms per call on Sedov 32^3 with block steps. The arithmetic is
numpy's, operation for operation, so the bits are the same."""
from __future__ import annotations

from numba import njit


@njit(cache=True)
def kick_rows(x, rate, rows, half):
    """x[rows] += half * rate[rows] (x of shape (n,) or (n, 3), half per row)."""
    xv = x.reshape(x.shape[0], -1)
    rv = rate.reshape(rate.shape[0], -1)
    for t in range(rows.size):
        i = rows[t]
        for k in range(xv.shape[1]):
            xv[i, k] += half[t] * rv[i, k]


@njit(cache=True)
def predict_all(x, rate, tick_begin, tick_end, now, tick, out):
    """out = x + (now - mid-step tick) tick * rate for every row: the value at tick
    ``now`` from the half-step value x."""
    xv = x.reshape(x.shape[0], -1)
    rv = rate.reshape(rate.shape[0], -1)
    ov = out.reshape(out.shape[0], -1)
    for i in range(xv.shape[0]):
        ahead = (now - 0.5 * (tick_begin[i] + tick_end[i])) * tick
        for k in range(xv.shape[1]):
            ov[i, k] = xv[i, k] + ahead * rv[i, k]
