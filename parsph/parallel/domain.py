"""Work decomposition and data exchange between ranks.

This first decomposition is *replicated*: every rank holds every particle in
the canonical (Morton key, id) order and owns a contiguous range of that order
(equal counts per rank), i.e. a contiguous Morton-key range, which is a
spatial domain. Each rank computes the stages of its own particles; after a
stage the owned slices of the fields it wrote are allgathered so that every
rank's copy (its "ghosts") is current. Because every particle's sums run
along the same key-ordered neighbour list whoever computes them, results are
bitwise identical on any number of ranks. The domain-decomposed version with
ghost exchange replaces ``share`` without changing the stages.
"""
from __future__ import annotations

import numpy as np
from mpi4py import MPI


def world() -> MPI.Comm:
    return MPI.COMM_WORLD


class Domain:
    """A communicator plus the owned range of the canonical particle order."""

    def __init__(self, comm: MPI.Comm | None = None) -> None:
        self.comm = comm if comm is not None else MPI.COMM_WORLD
        self.rank = self.comm.Get_rank()
        self.size = self.comm.Get_size()
        self.lo = self.hi = 0
        self._counts = np.zeros(self.size, np.int64)
        self._displs = np.zeros(self.size, np.int64)
        self.bytes_sent = 0
        self.bytes_received = 0

    @property
    def is_root(self) -> bool:
        return self.rank == 0

    def decompose(self, n: int) -> None:
        """Split n particles into contiguous ranges of near-equal count."""
        edges = (np.arange(self.size + 1, dtype=np.int64) * n) // self.size
        self._displs = edges[:-1].copy()
        self._counts = np.diff(edges)
        self.lo, self.hi = int(edges[self.rank]), int(edges[self.rank + 1])

    @property
    def owned(self) -> slice:
        return slice(self.lo, self.hi)

    def targets(self) -> np.ndarray:
        return np.arange(self.lo, self.hi, dtype=np.int64)

    def share(self, arr: np.ndarray) -> None:
        """Make every rank's copy of ``arr`` equal to the owners' values (in place)."""
        if self.size == 1:
            return
        per = int(np.prod(arr.shape[1:], dtype=np.int64))
        mine = np.ascontiguousarray(arr[self.lo:self.hi])
        recv = np.empty_like(arr)
        self.comm.Allgatherv(mine, [recv, self._counts * per, self._displs * per,
                                    MPI._typedict[arr.dtype.char]])
        arr[...] = recv
        self.bytes_sent += mine.nbytes * (self.size - 1)
        self.bytes_received += arr.nbytes - mine.nbytes

    def min(self, x: float) -> float:
        return self.comm.allreduce(x, op=MPI.MIN) if self.size > 1 else x

    def max(self, x: float) -> float:
        return self.comm.allreduce(x, op=MPI.MAX) if self.size > 1 else x

    def sum(self, x: np.ndarray | float):
        if self.size == 1:
            return x
        if isinstance(x, np.ndarray):
            out = np.empty_like(x)
            self.comm.Allreduce(x, out, op=MPI.SUM)
            return out
        return self.comm.allreduce(x, op=MPI.SUM)

    def all(self, flag: bool) -> bool:
        return bool(self.comm.allreduce(bool(flag), op=MPI.LAND)) if self.size > 1 else bool(flag)

    def owned_count(self) -> int:
        return self.hi - self.lo

    def owned_offset(self) -> int:
        """Where this rank's slab starts in a global array: exclusive scan of the counts."""
        if self.size == 1:
            return 0
        off = self.comm.exscan(self.owned_count(), op=MPI.SUM)
        return 0 if off is None else int(off)

    def n_total(self) -> int:
        return int(self.comm.allreduce(self.owned_count(), op=MPI.SUM)) if self.size > 1 \
            else self.owned_count()

    def any(self, flag: bool) -> bool:
        return bool(self.comm.allreduce(bool(flag), op=MPI.LOR)) if self.size > 1 else bool(flag)

    def allgather(self, obj) -> list:
        return self.comm.allgather(obj) if self.size > 1 else [obj]

    def bcast(self, obj):
        return self.comm.bcast(obj, root=0) if self.size > 1 else obj

    def gather_owned(self, arr: np.ndarray) -> np.ndarray | None:
        """The full array on rank 0, assembled from the owned slices (None elsewhere)."""
        if self.size == 1:
            return arr
        parts = self.comm.gather(np.ascontiguousarray(arr[self.lo:self.hi]), root=0)
        return np.concatenate(parts) if self.is_root else None

    def barrier(self) -> None:
        self.comm.Barrier()


def abort_world(code: int = 1) -> None:
    """End every rank of the job (used when one rank fails)."""
    MPI.COMM_WORLD.Abort(code)
