"""The force context: what the stages of one force evaluation share.

The work store supplies the rows (own particles, and ghosts on several
ranks), the ordering supplies the trees, the evaluator says which own rows
this evaluation updates; stages read fields through ``ctx.store`` and write
the rows they update through :meth:`ForceContext.out`."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from parsph.parallel import Domain
from parsph.particles import ParticleStore
from parsph.tree.groups import ALL_ROWS

#: runs of work per numba thread in a threaded kernel
THREAD_CHUNKS = 8


@dataclass
class ForceContext:
    """What one force evaluation's stages share."""

    store: ParticleStore  # the rows the stages see: own particles, with ghosts on several ranks
    domain: Domain
    period: np.ndarray
    lo: int = 0  # the own rows of ``store`` are lo..hi-1
    hi: int = 0
    distributed: bool = False  # more than one rank: ghosts and imported tree nodes
    threads: int = 1  # numba threads of this rank ([run] threads)
    targets: np.ndarray = None
    tree: object = None  # the tree over the rows of ``store``
    forest: object = None  # the serial tree's subtrees below this rank's top leaves
    roots: np.ndarray = None  # their root nodes in ``forest``
    own_top: np.ndarray = None  # and their top-tree nodes
    keys: np.ndarray = None  # Morton keys of the own particles
    cost: np.ndarray = None  # interactions per own particle in this evaluation
    enter_halo: object = None  # callable(radius or None, extra fields): ghosts for next stages
    essential_tree: object = None  # callable: the gravity walk's tree
    gather_all: object = None  # callable: every particle's pos, mass, hg (direct gravity)
    #: callable(own-row values): the values over the rows of the last work store (own rows
    #: and ghosts, the ghosts' from their owners; collective); the values themselves on 1 rank
    with_ghosts: object = None
    vel: np.ndarray = None  # velocities at the force time
    u: np.ndarray = None  # internal energies at the force time
    nbr_off: np.ndarray = None
    nbr_idx: np.ndarray = None
    kernel: int = 0
    norm: float = 1.0
    support: float = 2.0
    #: how far pairs reach, in support (h_i + h_j) / 2: 1 for the pair-mean h_ij, 2 for
    #: grad-h (pairs within the larger support, max(h_i, h_j) <= h_i + h_j)
    reach: float = 1.0
    #: the pair terms of the fused force loop, by name: each term effect puts its own
    #: here in prepare() and the force effect builds its loop from them
    pair_terms: dict = field(default_factory=dict)
    evaluated: bool = False  # True after the first evaluation (iterative h and |a_old| need one)
    length_scale: float = 1.0  # side of the key cube: the scale of the particle set
    pairs: int = 0  # neighbour pairs of the owned particles in the last evaluation
    nbr_buffer: np.ndarray | None = None  # reused neighbour-index storage
    cand_buffer: np.ndarray = field(default_factory=lambda: np.empty(4096, np.int64))
    #: one rank: the k-th search keeps its candidate pairs for the lists to filter
    #: (parsph.tree.kept_pairs); ``kept`` holds this evaluation's, or None
    keep_pairs: bool = False
    kept: object = None
    kept_buffers: object = None
    skin_lists: object = None  # the skin lists of the k-th search (one rank)
    kept_pause: int = 0  # evaluations left without keeping, after one whose h grew too much
    #: block time steps: the own rows (0-based) this evaluation updates, or None for all
    active: np.ndarray | None = None
    # the same as a uint8 flag per own row (ALL_ROWS: all)
    active_mask: np.ndarray = field(default_factory=lambda: ALL_ROWS)
    _compact: dict = field(default_factory=dict)

    @property
    def own(self) -> slice:
        return slice(self.lo, self.hi)

    @property
    def rows(self):
        """The own rows (0-based) this evaluation updates: all (a slice), or ``active``."""
        return slice(None) if self.active is None else self.active

    def set_targets(self) -> None:
        """ctx.targets: the store rows this evaluation updates."""
        self.targets = np.arange(self.lo, self.hi) if self.active is None else \
            self.lo + self.active

    def set_active(self, active: np.ndarray | None, n_own: int) -> None:
        """The own rows the next evaluation updates (None: all of them)."""
        self.active = active
        self.active_mask = ALL_ROWS
        if active is not None:
            self.active_mask = np.zeros(n_own, np.uint8)
            self.active_mask[active] = 1

    def out(self, name: str) -> np.ndarray:
        """The rows of field ``name`` for ``targets``, for a stage to write: the own
        rows themselves, or (block steps) a compact copy that :meth:`put_back`
        returns to the store after the stage."""
        arr = self.store[name]
        if self.active is None:
            return arr[self.own]
        if name not in self._compact:
            self._compact[name] = arr[self.targets]
        return self._compact[name]

    def put_back(self) -> None:
        for name, rows in self._compact.items():
            self.store[name][self.targets] = rows
        self._compact.clear()

    def run_kernel(self, serial, threaded, *args):
        """serial(*args), or with [run] threads > 1 threaded(chunks, *args): the
        same work cut into several runs per thread (walks differ in cost), the
        same bits."""
        if self.threads > 1:
            return threaded(THREAD_CHUNKS * self.threads, *args)
        return serial(*args)

    def grow_candidates(self) -> None:
        """Double the per-leaf candidate buffer of the group walks."""
        self.cand_buffer = np.empty(2 * self.cand_buffer.size, np.int64)
