"""A machine score measured in the benchmark's own process, so that figures of
different days (or of a busy and a quiet hour) can be compared.

This machine kind's speed drifts by 15-30% from hour to hour, and by more
when the other core is busy; an updates-per-second figure alone cannot say
whether parsph or the machine changed. The score times two fixed loops right
before and right after the timed work:

* compute: the cubic-spline kernel and its gradient at a fixed sequence of
  radii, the arithmetic of the pair loops, from registers;
* memory: a sum over a 64 MiB array, streamed from memory as the neighbour
  gathers of large sets are.

Each is divided by a reference rate (REFERENCE: what this machine kind gave
on 2026-12-20, during an hour when it ran about 1.5x slower than its best),
and the score is their geometric mean: a machine twice as fast scores 2.
``updates_per_second / score`` is then the figure to compare across days.
"""
from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

#: the loops' rates on this machine kind (2-core AMD EPYC, AVX2; one thread) on 2026-12-20
REFERENCE = {"compute_mevals_per_s": 350.0, "memory_gb_per_s": 16.0}
#: kernel evaluations per compute timing, and the memory loop's array
COMPUTE_N = 20_000_000
MEMORY_BYTES = 64 << 20


@njit(cache=True)
def _kernel_sweep(n: int) -> float:
    """sum of W(q) + dW(q) of the M4 spline over n radii q in [0, 2): a fixed,
    branchy arithmetic loop like the pair loops' (returned so it is not elided)."""
    total = 0.0
    step = 2.0 / n
    for i in range(n):
        q = i * step
        if q < 1.0:
            w = 1.0 - 1.5 * q * q + 0.75 * q * q * q
            dw = -3.0 * q + 2.25 * q * q
        else:
            t = 2.0 - q
            w = 0.25 * t * t * t
            dw = -0.75 * t * t
        total += w + dw / (1.0 + q)
    return total


@njit(cache=True, fastmath=True)
def _stream_sum(a: np.ndarray) -> float:
    """sum of ``a``; fastmath lets it vectorise, so memory, not the adder, sets its pace."""
    total = 0.0
    for i in range(a.size):
        total += a[i]
    return total


def _median_seconds(work, repeats: int = 5) -> float:
    """The median of ``repeats`` timings: the machine's pace now, not its best moment."""
    seconds = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        work()
        seconds.append(time.perf_counter() - t0)
    return float(np.median(seconds))


def machine_rates() -> dict[str, float]:
    """The two loops' rates now (the median of five timings each, compiled first)."""
    _kernel_sweep(1000)
    data = np.ones(MEMORY_BYTES // 8)
    _stream_sum(data[:1000])
    compute = _median_seconds(lambda: _kernel_sweep(COMPUTE_N))
    memory = _median_seconds(lambda: _stream_sum(data))
    return {"compute_mevals_per_s": COMPUTE_N / compute / 1e6,
            "memory_gb_per_s": MEMORY_BYTES / memory / 1e9}


def machine_score(rates: dict[str, float]) -> float:
    """Geometric mean of the rates over their REFERENCE values (1.0: the reference)."""
    ratios = [rates[k] / REFERENCE[k] for k in REFERENCE]
    return float(math.exp(sum(math.log(r) for r in ratios) / len(ratios)))


def scored(before: dict[str, float], after: dict[str, float]) -> dict:
    """The JSON record of the two measurements around the timed work and their score."""
    mean = {k: 0.5 * (before[k] + after[k]) for k in REFERENCE}
    return {"before": before, "after": after, "reference": REFERENCE,
            "score": machine_score(mean)}
