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


#: the bands that settle most selections: a narrow one around last step's k-th distance
#: (about 5 of the box's 58 values inside it; it settles every row of the box), then one
#: around this step's estimate from the count inside the guess, then a wide one around
#: last step's. A search radius guess is GUESS_MARGIN above last step's distance
#: (SmoothingLength's 2.1 h against 2 h). In a Plummer sphere, whose particles move half
#: an h a step, the narrow band settles 14% of the rows; of the rest, the wide one would
#: settle 41% and the estimate's 98% (about 14 values inside it, of 60). The selections
#: of the sphere's h search took 1.3x less time with it.
GUESS_MARGIN = 1.05
NARROW, BAND, ESTIMATE = 0.005, 0.02, 0.05


# called, not inlined: its callers (three searches) then share one compile
@njit(cache=True)
def select_near(buf, m, k, guess, band, heap):
    """The k-th smallest (0-based) of buf[:m], as :func:`select_kth`, looked for first
    among the values within NARROW of last step's answer (guess / GUESS_MARGIN,
    squared), then within ESTIMATE of guess ((k + 1/2) / n)^(1/3), n the values below
    guess^2 (where the k-th of n values of a locally uniform density would lie), then
    within BAND of last step's answer: when the counts below and above a band bracket
    k, the answer is the (k - below)-th of the few values inside it. Exact either way."""
    last = guess / GUESS_MARGIN
    for attempt in range(3):
        centre, width = last, NARROW if attempt == 0 else BAND
        if attempt == 1:
            inside = 0
            for q in range(m):  # a count, in vector lanes
                inside += buf[q] < guess * guess
            if inside <= k:
                continue
            centre, width = guess * ((k + 0.5) / inside) ** (1.0 / 3.0), ESTIMATE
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
