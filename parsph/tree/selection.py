"""The k-th smallest of a set of values: a bounded max-heap of the smaller side, and
a first look inside a narrow band around last step's answer."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _sift_down(heap, k, p=0):
    """Restore the max-heap property below position p (the root by default)."""
    while True:
        c = 2 * p + 1
        if c >= k:
            break
        if c + 1 < k and heap[c + 1] > heap[c]:
            c += 1
        if heap[c] > heap[p]:
            heap[c], heap[p] = heap[p], heap[c]
            p = c
        else:
            break


@njit(cache=True)
def _heapify(heap, k):
    for s in range(k // 2 - 1, -1, -1):
        _sift_down(heap, k, s)


@njit(cache=True)
def select_kth(buf, m, k, heap):
    """The k-th smallest (0-based) of buf[:m], by a bounded max-heap (``heap``: scratch
    of at least min(k + 1, m - k) slots) of the smaller side: the k + 1 smallest values,
    or the m - k largest negated (negation is exact). Near the top, as in the k-th
    neighbour of a guessed radius (k = 49 of about 58), the heap holds a handful of
    values and most candidates cost one comparison: about twice as fast as quickselect."""
    if k < m - k:
        s, sign = k + 1, 1.0
    else:
        s, sign = m - k, -1.0
    for q in range(s):
        heap[q] = sign * buf[q]
    _heapify(heap, s)
    for q in range(s, m):
        v = sign * buf[q]
        if v < heap[0]:
            heap[0] = v
            _sift_down(heap, s)
    return sign * heap[0]


#: the bands around last step's k-th distance that settle most selections, the narrow
#: one first (about 5 values of the box's 58 inside it, 16 inside the wide one; a
#: selection there took 14 ms for 64,000 particles against 24): a search radius
#: guess is GUESS_MARGIN above that distance (SmoothingLength's 2.1 h against 2 h)
GUESS_MARGIN = 1.05
NARROW, BAND = 0.005, 0.02


# called, not inlined: its callers (three searches) then share one compile
@njit(cache=True)
def select_near(buf, m, k, guess, band, heap):
    """The k-th smallest (0-based) of buf[:m], as :func:`select_kth`, looked for first
    among the values within NARROW, then within BAND, of last step's answer
    (guess / GUESS_MARGIN, squared): when the counts below and above a band bracket k,
    the answer is the (k - below)-th of the few values inside it. Exact either way."""
    centre = guess / GUESS_MARGIN
    for width in (NARROW, BAND):
        lo2 = (centre * (1.0 - width)) ** 2
        hi2 = (centre * (1.0 + width)) ** 2
        below = 0
        under = 0
        for q in range(m):  # counts, in vector lanes
            below += buf[q] < lo2
            under += buf[q] < hi2
        if below <= k < under:
            n = np.int64(0)  # not a literal 0: select_kth then compiles once, for int64
            for q in range(m):
                band[n] = buf[q]
                n += (buf[q] >= lo2) & (buf[q] < hi2)
            return select_kth(band, n, k - below, heap)
    return select_kth(buf, m, k, heap)
