"""Wall-clock timers per phase, so every run shows where its time went."""
from __future__ import annotations

import time
from contextlib import contextmanager

PHASES = ("tree", "smoothing", "neighbours", "density", "eos", "force", "gravity", "exchange",
          "integrate", "radiation", "io", "diagnostics")


class Timers:
    """Seconds per phase, each booked once: a phase timed inside another (the ghost
    exchange of the smoothing stage, the essential-tree exchange of the gravity walk)
    is taken out of the enclosing one, so the shares of a run add up to at most 100%."""

    def __init__(self) -> None:
        self.total = {p: 0.0 for p in PHASES}
        self.step = {p: 0.0 for p in PHASES}
        self._inner: list[float] = []  # per open phase: the seconds of phases inside it

    @contextmanager
    def __call__(self, phase: str):
        t0 = time.perf_counter()
        self._inner.append(0.0)
        try:
            yield
        finally:
            dt = time.perf_counter() - t0
            own = dt - self._inner.pop()
            if self._inner:
                self._inner[-1] += dt
            self.total[phase] = self.total.get(phase, 0.0) + own
            self.step[phase] = self.step.get(phase, 0.0) + own

    def start_step(self) -> None:
        self.step = {p: 0.0 for p in self.total}

    def summary_rows(self, wall: float) -> list[tuple[str, float, float]]:
        rows = [(p, t, 100.0 * t / wall if wall > 0 else 0.0) for p, t in self.total.items() if t > 0]
        rows.sort(key=lambda r: -r[1])
        return rows
