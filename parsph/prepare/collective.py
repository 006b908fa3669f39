"""What every preparation does on the job's ranks: a scratch run folder, the
particles in one agreed order, the single writer, the log lines."""
from __future__ import annotations

import shutil
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from parsph.parallel import Domain

#: seconds between the progress lines of a long preparation
PROGRESS_EVERY = 30.0


def say(domain: Domain, text: str) -> None:
    """A log line on rank 0 (stderr: the run's own output stays clean)."""
    if domain.is_root:
        print(text, file=sys.stderr, flush=True)


@contextmanager
def scratch_folder(domain: Domain) -> Iterator[str]:
    """A run folder for a preparation's simulation (made and removed by rank 0)."""
    tmp = domain.bcast(tempfile.mkdtemp(prefix="parsph-prepare-") if domain.is_root else None)
    try:
        yield tmp
    finally:
        domain.barrier()
        if domain.is_root:
            shutil.rmtree(tmp, ignore_errors=True)


def canonical(domain: Domain, arr: np.ndarray) -> np.ndarray:
    """Every rank's rows in rank order, on every rank: the canonical (Morton key, id)
    order, which is the store order of a one-rank run, so a sum over it has the same
    bits on any rank count."""
    return domain.allgatherv(np.ascontiguousarray(arr))


def by_id(sim, names: tuple[str, ...]) -> dict | None:
    """These fields of every particle in particle-ID order on rank 0 (None elsewhere)."""
    d = sim.domain
    ids = d.gather_owned(sim.store["id"])
    cols = {k: d.gather_owned(sim.store[k]) for k in names}
    if not d.is_root:
        return None
    order = np.argsort(ids, kind="stable")
    return {k: v[order].copy() for k, v in cols.items()}


def store_once(domain: Domain, path: Path, write: Callable[[], None]) -> None:
    """Rank 0 writes (the writer makes a temporary file and renames it); the
    others wait until the file is complete. A failed write ends every rank with
    the same error."""
    error = None
    if domain.is_root:
        try:
            write()
        except OSError as exc:
            error = f"cannot store {path}: {exc}"
    error = domain.bcast(error)
    if error:
        from parsph.errors import RunError

        raise RunError(error)
    domain.barrier()


class Progress:
    """A line on rank 0 every PROGRESS_EVERY seconds of a long loop."""

    def __init__(self, domain: Domain, every: float = PROGRESS_EVERY) -> None:
        self.domain = domain
        self.every = every
        self.t0 = self.last = time.perf_counter()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def tick(self, text: Callable[[], str]) -> None:
        now = time.perf_counter()
        if self.domain.is_root and now - self.last >= self.every:
            self.last = now
            say(self.domain, f"  ... {text()} ({now - self.t0:.0f} s)")
