"""A rank's view of the job: its communicator, the particles it owns, and the
collectives every other module uses.

Each rank holds only the particles of its own domain, a contiguous range of
the canonical (Morton key, id) order (see :mod:`parsph.parallel.decompose`),
stored in that order; ``owned`` is therefore the whole of a rank's store.
Ghosts (:mod:`parsph.parallel.halo`) and imported tree nodes
(:mod:`parsph.parallel.essential`) live only for one force evaluation.
Every byte sent by point-to-point style exchanges is counted for the run log.
"""
from __future__ import annotations

import numpy as np
from mpi4py import MPI


def world() -> MPI.Comm:
    """The job's communicator (importing this module initialises MPI)."""
    return MPI.COMM_WORLD


def self_comm() -> MPI.Comm:
    """A communicator of this process alone (work every rank does by itself)."""
    return MPI.COMM_SELF


class Domain:
    """A communicator, the owned particle count and the exchange accounting."""

    def __init__(self, comm: MPI.Comm | None = None) -> None:
        self.comm = comm if comm is not None else MPI.COMM_WORLD
        self.rank = self.comm.Get_rank()
        self.size = self.comm.Get_size()
        self.n_own = 0
        self.bytes_sent = 0
        self.bytes_received = 0
        self.bytes_gathered = 0  # of bytes_received: by allgathers (every rank gets all)
        self.exchange_counts: dict[str, int] = {}  # ghosts, imported nodes, ... of the last step
        self.exchange_totals: dict[str, int] = {}  # their sums over the steps

    @property
    def is_root(self) -> bool:
        return self.rank == 0

    @property
    def owned(self) -> slice:
        """The owned rows of the persistent store: all of them."""
        return slice(0, self.n_own)

    # ---- reductions ------------------------------------------------------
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

    def reduce_array(self, x: np.ndarray, op: str) -> np.ndarray:
        """Element-wise allreduce of an int64/float64 array ('sum', 'min' or 'max')."""
        if self.size == 1:
            return x.copy()
        out = np.empty_like(x)
        self.comm.Allreduce(x, out, op={"sum": MPI.SUM, "min": MPI.MIN, "max": MPI.MAX}[op])
        return out

    def all(self, flag: bool) -> bool:
        return bool(self.comm.allreduce(bool(flag), op=MPI.LAND)) if self.size > 1 else bool(flag)

    def any(self, flag: bool) -> bool:
        return bool(self.comm.allreduce(bool(flag), op=MPI.LOR)) if self.size > 1 else bool(flag)

    def owned_count(self) -> int:
        return self.n_own

    def owned_offset(self) -> int:
        """Where this rank's slab starts in a global array: exclusive scan of the counts."""
        if self.size == 1:
            return 0
        off = self.comm.exscan(self.owned_count(), op=MPI.SUM)
        return 0 if off is None else int(off)

    def n_total(self) -> int:
        return int(self.comm.allreduce(self.owned_count(), op=MPI.SUM)) if self.size > 1 \
            else self.owned_count()

    def allgather(self, obj) -> list:
        return self.comm.allgather(obj) if self.size > 1 else [obj]

    def gather(self, obj) -> list | None:
        """Every rank's ``obj`` in rank order on rank 0 (None elsewhere)."""
        return self.comm.gather(obj, root=0) if self.size > 1 else [obj]

    def bcast(self, obj):
        return self.comm.bcast(obj, root=0) if self.size > 1 else obj

    def barrier(self) -> None:
        self.comm.Barrier()

    # ---- array exchanges ---------------------------------------------------
    def allgatherv(self, arr: np.ndarray) -> np.ndarray:
        """Every rank's rows of ``arr`` concatenated in rank order."""
        if self.size == 1:
            return arr.copy()
        per = int(np.prod(arr.shape[1:], dtype=np.int64))
        counts = np.array(self.comm.allgather(arr.shape[0]), np.int64)
        out = np.empty((int(counts.sum()),) + arr.shape[1:], arr.dtype)
        displs = np.concatenate(([0], np.cumsum(counts)[:-1]))
        self.comm.Allgatherv(np.ascontiguousarray(arr),
                             [out, counts * per, displs * per, MPI._typedict[arr.dtype.char]])
        self.bytes_sent += arr.nbytes * (self.size - 1)
        self.bytes_received += out.nbytes - arr.nbytes
        self.bytes_gathered += out.nbytes - arr.nbytes
        return out

    def alltoall_counts(self, send_counts: np.ndarray) -> np.ndarray:
        """How many rows each rank sends to this one, given what this one sends each."""
        recv = np.empty(self.size, np.int64)
        self.comm.Alltoall(np.ascontiguousarray(send_counts, dtype=np.int64), recv)
        return recv

    def alltoallv(self, arr: np.ndarray, send_counts: np.ndarray,
                  recv_counts: np.ndarray) -> np.ndarray:
        """Rows of ``arr`` (grouped by destination rank, ``send_counts`` each) delivered;
        the received rows come grouped by source rank in rank order."""
        if self.size == 1:
            return arr.copy()
        per = int(np.prod(arr.shape[1:], dtype=np.int64))
        out = np.empty((int(recv_counts.sum()),) + arr.shape[1:], arr.dtype)
        sd = np.concatenate(([0], np.cumsum(send_counts)[:-1]))
        rd = np.concatenate(([0], np.cumsum(recv_counts)[:-1]))
        t = MPI._typedict[arr.dtype.char]
        self.comm.Alltoallv([np.ascontiguousarray(arr), send_counts * per, sd * per, t],
                            [out, recv_counts * per, rd * per, t])
        mine = int(send_counts[self.rank]) * per * arr.itemsize
        self.bytes_sent += arr.nbytes - mine
        self.bytes_received += out.nbytes - mine
        return out

    def gather_owned(self, arr: np.ndarray) -> np.ndarray | None:
        """The full array on rank 0, assembled from the owned rows (None elsewhere)."""
        if self.size == 1:
            return arr
        parts = self.comm.gather(np.ascontiguousarray(arr[self.owned]), root=0)
        return np.concatenate(parts) if self.is_root else None


def abort_world(code: int = 1) -> None:
    """End every rank of the job (used when one rank fails)."""
    MPI.COMM_WORLD.Abort(code)
