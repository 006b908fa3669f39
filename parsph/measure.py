"""How ``parsph bench`` and ``parsph study`` measure cost: warm the kernels up
untimed, time the work with every rank lined up at both ends, count what
was done.

Numba compiles (or loads from its cache) on first call, so a measurement
always runs the same variant once before the clock starts; the warm-up's own
time is kept apart (``bench`` reports it as the first step including compile).
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable


def warm(work: Callable[[], Any]) -> float:
    """Run ``work`` once (compiling what it calls); its wall seconds."""
    t0 = time.perf_counter()
    work()
    return time.perf_counter() - t0


def timed(work: Callable[[], Any], barrier: Callable[[], None] | None = None, repeats: int = 1,
          clock: Callable[[], float] = time.perf_counter,
          agree: Callable[[float], float] | None = None) -> tuple[Any, float]:
    """(result of the last call, fastest of ``repeats`` calls of ``work``).

    ``barrier`` lines the ranks up before the clock starts and before it stops,
    so the time is the slowest rank's; ``clock`` may be a phase timer instead of
    the wall clock, and ``agree`` turns one rank's seconds into the job's (e.g.
    the maximum over ranks)."""
    best, result = math.inf, None
    for _ in range(repeats):
        if barrier is not None:
            barrier()
        c0 = clock()
        result = work()
        if barrier is not None:
            barrier()
        seconds = clock() - c0
        best = min(best, agree(seconds) if agree is not None else seconds)
    return result, best


def particle_updates(sim) -> int:
    """Particle updates of the run so far on all ranks (one particle through one
    accepted step; a block-step cycle counts only the active particles)."""
    return int(sim.domain.sum(sim.work["updates"]))
