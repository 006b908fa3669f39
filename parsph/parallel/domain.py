"""A rank's view of the job: its communicator, the particles it owns, and the
collectives every other module uses.

Each rank holds only the particles of its own domain, a contiguous range of
the canonical (Morton key, id) order (see :mod:`parsph.parallel.decompose`),
stored in that order; ``owned`` is therefore the whole of a rank's store.
Ghosts (:mod:`parsph.parallel.halo`) and imported tree nodes
(:mod:`parsph.parallel.essential`) live only for one force evaluation.

Rows of particle data travel point to point (:meth:`Domain.send_rows`), only
between the ranks that exchange something; the collectives carry a constant
amount per rank (counts, reductions, a few summary boxes, the top-leaf records),
so no rank receives anything that grows with N. Every byte and message is
counted for the run log, and :attr:`Domain.log`, when set to a list, records
each call: (kind, bytes this rank contributes, bytes it receives).
"""
from __future__ import annotations

import pickle

import numpy as np
from mpi4py import MPI

#: message tags of the point-to-point exchanges
TAG_ROWS, TAG_ARRAYS = 11, 12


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
        self.messages_sent = 0  # point-to-point messages
        self.messages_received = 0
        self.exchange_counts: dict[str, int] = {}  # ghosts, imported nodes, ... of the last step
        self.exchange_totals: dict[str, int] = {}  # their sums over the steps
        self.log: list[tuple[str, int, int]] | None = None  # every call, when a list

    def _note(self, kind: str, out_bytes: int, in_bytes: int) -> None:
        if self.log is not None:
            self.log.append((kind, int(out_bytes), int(in_bytes)))

    @property
    def is_root(self) -> bool:
        return self.rank == 0

    @property
    def owned(self) -> slice:
        """The owned rows of the persistent store: all of them."""
        return slice(0, self.n_own)

    # ---- reductions ------------------------------------------------------
    def _allreduce(self, x, op):
        self._note("allreduce", 8, 8)
        return self.comm.allreduce(x, op=op)

    def min(self, x: float) -> float:
        return self._allreduce(x, MPI.MIN) if self.size > 1 else x

    def max(self, x: float) -> float:
        return self._allreduce(x, MPI.MAX) if self.size > 1 else x

    def sum(self, x: np.ndarray | float):
        if self.size == 1:
            return x
        if isinstance(x, np.ndarray):
            return self.reduce_array(x, "sum")
        return self._allreduce(x, MPI.SUM)

    def reduce_array(self, x: np.ndarray, op: str) -> np.ndarray:
        """Element-wise allreduce of an int64/float64 array ('sum', 'min' or 'max')."""
        if self.size == 1:
            return x.copy()
        out = np.empty_like(x)
        self._note("allreduce", x.nbytes, x.nbytes)
        self.comm.Allreduce(x, out, op={"sum": MPI.SUM, "min": MPI.MIN, "max": MPI.MAX}[op])
        return out

    def all(self, flag: bool) -> bool:
        return bool(self._allreduce(bool(flag), MPI.LAND)) if self.size > 1 else bool(flag)

    def any(self, flag: bool) -> bool:
        return bool(self._allreduce(bool(flag), MPI.LOR)) if self.size > 1 else bool(flag)

    def owned_count(self) -> int:
        return self.n_own

    def owned_offset(self) -> int:
        """Where this rank's slab starts in a global array: exclusive scan of the counts."""
        return self.offset_of(self.owned_count())

    def offset_of(self, count: int) -> int:
        """The sum of ``count`` over the lower ranks (exclusive scan)."""
        if self.size == 1:
            return 0
        self._note("exscan", 8, 8)
        off = self.comm.exscan(int(count), op=MPI.SUM)
        return 0 if off is None else int(off)

    def n_total(self) -> int:
        return int(self._allreduce(self.owned_count(), MPI.SUM)) if self.size > 1 \
            else self.owned_count()

    def _pickled(self, obj) -> int:
        return len(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)) if self.log is not None \
            else 0

    def allgather(self, obj) -> list:
        """Every rank's (small) ``obj`` in rank order."""
        if self.size == 1:
            return [obj]
        out = self.comm.allgather(obj)
        if self.log is not None:
            self._note("allgather", self._pickled(obj), sum(self._pickled(o) for o in out))
        return out

    def gather(self, obj) -> list | None:
        """Every rank's ``obj`` in rank order on rank 0 (None elsewhere)."""
        if self.size == 1:
            return [obj]
        out = self.comm.gather(obj, root=0)
        if self.log is not None:
            self._note("gather", self._pickled(obj), sum(self._pickled(o) for o in out or []))
        return out

    def bcast(self, obj):
        if self.size == 1:
            return obj
        out = self.comm.bcast(obj, root=0)
        if self.log is not None:
            n = self._pickled(out)
            self._note("bcast", n if self.is_root else 0, n)
        return out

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
        self._note("allgatherv", arr.nbytes + 8, out.nbytes + 8 * self.size)
        return out

    def alltoall_counts(self, send_counts: np.ndarray) -> np.ndarray:
        """How many rows each rank sends to this one, given what this one sends each
        (row r of a (P, k) array: k counts for rank r; a collective of k integers per
        rank pair, 8 k P bytes each way per rank)."""
        send = np.ascontiguousarray(send_counts, dtype=np.int64)
        recv = np.empty_like(send)
        self.comm.Alltoall(send, recv)
        self._note("alltoall", send.nbytes, recv.nbytes)
        return recv

    def send_rows(self, arr: np.ndarray, send_counts: np.ndarray,
                  recv_counts: np.ndarray) -> np.ndarray:
        """Rows of ``arr`` (grouped by destination rank, ``send_counts`` each) delivered
        point to point, one message per rank pair with rows to move; the received rows
        come grouped by source rank in rank order (this rank's own rows in place)."""
        if self.size == 1:
            return arr.copy()
        arr = np.ascontiguousarray(arr)
        out = np.empty((int(recv_counts.sum()),) + arr.shape[1:], arr.dtype)
        sd = np.concatenate(([0], np.cumsum(send_counts)))
        rd = np.concatenate(([0], np.cumsum(recv_counts)))
        me = self.rank
        out[rd[me]:rd[me + 1]] = arr[sd[me]:sd[me + 1]]
        reqs = [self.comm.Irecv(out[rd[r]:rd[r + 1]], source=r, tag=TAG_ROWS)
                for r in range(self.size) if r != me and recv_counts[r] > 0]
        reqs += [self.comm.Isend(arr[sd[r]:sd[r + 1]], dest=r, tag=TAG_ROWS)
                 for r in range(self.size) if r != me and send_counts[r] > 0]
        MPI.Request.Waitall(reqs)
        row = arr.itemsize * int(np.prod(arr.shape[1:], dtype=np.int64))
        self._count_p2p(np.delete(send_counts, me) * row, np.delete(recv_counts, me) * row)
        return out

    def send_packed(self, arrays: list[np.ndarray], send_counts: np.ndarray,
                    recv_counts: np.ndarray) -> list[np.ndarray]:
        """:meth:`send_rows` of several arrays with the same rows (any dtypes) in one
        message per rank pair: each row's bytes side by side, split again on arrival."""
        if not arrays:
            return []
        widths = [a.itemsize * int(np.prod(a.shape[1:], dtype=np.int64)) for a in arrays]
        packed = np.concatenate([np.ascontiguousarray(a).view(np.uint8).reshape(a.shape[0], w)
                                 for a, w in zip(arrays, widths)], axis=1)
        got = self.send_rows(packed, send_counts, recv_counts)
        edges = np.concatenate(([0], np.cumsum(widths)))
        return [np.ascontiguousarray(got[:, edges[i]:edges[i + 1]]).view(a.dtype)
                .reshape((got.shape[0],) + a.shape[1:]) for i, a in enumerate(arrays)]

    def send_arrays(self, to: dict[int, np.ndarray], sources: list[int],
                    dtype, tail: tuple = ()) -> dict[int, np.ndarray]:
        """Point to point: ``to[r]`` to each rank r, and one array from each rank of
        ``sources`` (sized on arrival), where the two sides agree on who sends to whom."""
        reqs = [self.comm.Isend(np.ascontiguousarray(a, dtype=dtype), dest=r, tag=TAG_ARRAYS)
                for r, a in to.items()]
        got = {}
        status = MPI.Status()
        per = int(np.prod(tail, dtype=np.int64))
        for r in sources:
            self.comm.Probe(source=r, tag=TAG_ARRAYS, status=status)
            n = status.Get_count(MPI._typedict[np.dtype(dtype).char]) // per
            got[r] = np.empty((n,) + tuple(tail), dtype)
            self.comm.Recv(got[r], source=r, tag=TAG_ARRAYS)
        MPI.Request.Waitall(reqs)
        self._count_p2p(np.array([a.nbytes for a in to.values()], np.int64),
                        np.array([a.nbytes for a in got.values()], np.int64))
        return got

    def _count_p2p(self, sent: np.ndarray, received: np.ndarray) -> None:
        """Account point-to-point bytes (one message per nonzero entry)."""
        self.bytes_sent += int(sent.sum())
        self.bytes_received += int(received.sum())
        self.messages_sent += int(np.count_nonzero(sent))
        self.messages_received += int(np.count_nonzero(received))
        self._note("p2p", int(sent.sum()), int(received.sum()))

    def gather_owned(self, arr: np.ndarray) -> np.ndarray | None:
        """The full array on rank 0, assembled from the owned rows (None elsewhere)."""
        if self.size == 1:
            return arr
        parts = self.comm.gather(np.ascontiguousarray(arr[self.owned]), root=0)
        self._note("gather", arr[self.owned].nbytes, sum(p.nbytes for p in parts or []))
        return np.concatenate(parts) if self.is_root else None


def abort_world(code: int = 1) -> None:
    """End every rank of the job (used when one rank fails)."""
    MPI.COMM_WORLD.Abort(code)
