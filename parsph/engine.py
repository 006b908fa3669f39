"""The step loop. It assembles the effects a scene asks for, allocates only
their fields, runs their stages in order, shares what each stage wrote, picks
the global time step, writes outputs and times every phase."""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from parsph.effects import STAGE_ORDER, assemble
from parsph.errors import RunError, SceneError
from parsph.ics import GENERATORS
from parsph.integrate import make_integrator
from parsph.integrate.timestep import cooling_dts, force_dts
from parsph.parallel import Domain
from parsph.parallel.decompose import Decomposition
from parsph.parallel.essential import GravityExchange
from parsph.parallel.halo import Halo
from parsph.physics.gravity import GROUP_SIZE as GRAVITY_GROUP
from parsph.particles import ParticleStore
from parsph.timers import Timers
from parsph.tree import build_tree, morton_keys, sort_order
from parsph.tree.octree import build_forest
from parsph.tree.search import list_minimum, walk_groups
from parsph.units import Units

BASE_FIELDS = ("pos", "vel", "mass", "id", "acc", "cost")

#: the timer each stage is booked to
STAGE_TIMER = {"smoothing": "smoothing", "neighbours": "neighbours", "density": "density",
               "eos": "eos", "switches": "eos", "force": "force", "gravity": "gravity",
               "external": "force"}


#: runs of work per numba thread in a threaded kernel
THREAD_CHUNKS = 8


def _start_threads(n: int) -> None:
    """numba's thread pool for [run] threads = n (at most the machine's cores)."""
    import numba

    if n > numba.config.NUMBA_NUM_THREADS:
        raise SceneError(f"run.threads = {n}, but numba has {numba.config.NUMBA_NUM_THREADS} "
                         "threads here (set NUMBA_NUM_THREADS or use fewer)")
    numba.set_num_threads(n)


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
    enter_halo: object = None  # callable(radius or None): ghosts for the next stages
    essential_tree: object = None  # callable: the gravity walk's tree
    gather_all: object = None  # callable: every particle's pos, mass, hg (direct gravity)
    vel: np.ndarray = None  # velocities at the force time
    u: np.ndarray = None  # internal energies at the force time
    nbr_off: np.ndarray = None
    nbr_idx: np.ndarray = None
    kernel: int = 0
    norm: float = 1.0
    support: float = 2.0
    viscosity: tuple | None = None
    conductivity: float | None = None  # alpha_u of the artificial conductivity, or off
    balsara: np.ndarray | None = None
    reconstruct: tuple | None = None  # (velocity-gradient field name, eta_crit) or off
    #: the pair terms of the fused force loop, by name: each term effect puts its own
    #: here in prepare() and the force effect builds its loop from them
    pair_terms: dict = field(default_factory=dict)
    evaluated: bool = False  # True after the first evaluation (iterative h and |a_old| need one)
    length_scale: float = 1.0  # side of the key cube: the scale of the particle set
    pairs: int = 0  # neighbour pairs of the owned particles in the last evaluation
    nbr_buffer: np.ndarray | None = None  # reused neighbour-index storage
    cand_buffer: np.ndarray = field(default_factory=lambda: np.empty(4096, np.int64))
    #: block time steps: the own rows (0-based) this evaluation updates, or None for all
    active: np.ndarray | None = None
    active_mask: np.ndarray | None = None  # the same as a uint8 flag per own row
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


@dataclass
class RunResult:
    steps: int
    t: float
    wall: float
    updates_per_second: float
    dt_history: list = field(default_factory=list)
    stopped: str = "end"  # or "signal": a checkpoint was written and the run stopped


class Simulation:
    """One run of one scene on the ranks of ``comm``."""

    def __init__(self, scene, comm=None, out_dir: str | Path | None = None,
                 quiet: bool = False, store: ParticleStore | None = None,
                 overwrite: bool = True, store_is_share: bool = False) -> None:
        from parsph.io.output import RunOutput

        self.scene = scene
        self.domain = Domain(comm)
        self.timers = Timers()
        self.effects = assemble(scene)
        self.integrator = make_integrator(scene)
        self.fields = self._declared_fields()
        d = scene.domain
        self.period = np.array([d.box_hi[k] - d.box_lo[k] if d.periodic[k] else 0.0
                                for k in range(3)])
        self.box_lo = np.array(d.box_lo, dtype=float)
        self.leaf_size = scene.hydro.leaf_size if scene.hydro else 8
        self._vel_own = self._u_own = None
        self._in_work = False  # ctx.store is a work store of own rows plus ghosts
        # no rank boundary may cut a tree leaf or a gravity walk group
        self.decomp = Decomposition(self.domain, max(self.leaf_size, GRAVITY_GROUP), d.rebalance)
        self.halo = Halo(self.domain)
        self.gravity_exchange = GravityExchange(self.domain)
        # initial conditions are made whole on every rank; each keeps an equal share
        # and the first sort moves every particle to its domain
        self.store = store if store_is_share else self._my_share(
            store if store is not None else self._initial_store())
        self.domain.n_own = self.store.n
        self.ctx = ForceContext(self.store, self.domain, self.period, hi=self.store.n,
                                distributed=self.domain.size > 1, threads=scene.run.threads)
        if scene.run.threads > 1:
            _start_threads(scene.run.threads)
        self.ctx.enter_halo = self._enter_halo
        self.ctx.essential_tree = self._essential_tree
        self.ctx.gather_all = self._gather_all
        self._refresh_fields = self._fields_to_refresh()
        for e in self.effects:  # static options (kernel, viscosity terms) the time step reads too
            e.prepare(self.ctx)
        self.t = 0.0
        self.step_count = 0
        self.dt_next = 0.0
        self.dt_history: list[float] = []
        # this rank's particle updates, force evaluations and (block steps) steps cut
        # short by the limiter, over the steps of this Simulation
        self.work = {"updates": 0, "evaluations": 0, "woken": 0}
        self.last_updates = 0
        self.restarted = False
        self.units = Units.from_scene(scene.units)
        # test hook: "RANK:STEP" raises on that rank alone at that step, to show that
        # one failing rank ends the whole job
        fault = os.environ.get("PARSPH_FAULT_RAISE", "")
        self._fault = tuple(int(v) for v in fault.split(":")) if fault else None
        self.output = RunOutput(self, out_dir, quiet=quiet, overwrite=overwrite)

    # ---- set-up ---------------------------------------------------------
    def _declared_fields(self) -> list[str]:
        names = list(BASE_FIELDS)
        for e in self.effects:
            names += [f for f in e.fields if f not in names]
        if self.scene.energy_equation:
            names += [f for f in self.integrator.fields if f not in names]
        else:
            names += [f for f in self.integrator.fields if f != "upred" and f not in names]
        return names

    def _initial_store(self) -> ParticleStore:
        gen = GENERATORS[self.scene.initial_kind]
        data = gen.generate(self.scene.initial, self.scene)
        n = data["pos"].shape[0]
        store = ParticleStore(n, self.fields)
        for k, v in data.items():
            store[k] = v
        if "id" not in data:
            store["id"] = np.arange(n, dtype=np.int64)
        store["cost"] = 1
        self.wrap_periodic(store["pos"])
        return store

    def _my_share(self, store: ParticleStore) -> ParticleStore:
        """This rank's equal share of a full particle set (the first sort then
        moves every particle to the rank of its domain)."""
        P, r = self.domain.size, self.domain.rank
        if P == 1:
            return store
        a, b = r * store.n // P, (r + 1) * store.n // P
        return ParticleStore.from_arrays({k: v.copy() for k, v in store.rows(slice(a, b)).items()})

    def _fields_to_refresh(self) -> list[str]:
        """Fields a stage before the force writes and some effect reads: they
        travel to the ghosts again between density and force."""
        written = [f for e in self.effects for st in ("density", "eos", "switches")
                   for f in e.writes.get(st, ())]
        read = {f for e in self.effects for f in e.reads}
        return [f for f in dict.fromkeys(written) if f in read]

    def pipeline(self) -> dict:
        """The assembled pipeline, for ``parsph info`` and the run log."""
        stages = []
        for stage in STAGE_ORDER:
            for e in self.effects:
                if stage in e.stages():
                    stages.append((stage, e.name, e.writes.get(stage, ())))
        return {
            "effects": [e.name for e in self.effects],
            "integrator": self.integrator.name,
            "fields": list(self.fields),
            "stages": stages,
            "exchanged": self._exchanged(),
            "outputs": self.output.datasets(),
        }

    def _exchanged(self) -> list[str]:
        """What travels between ranks in a force evaluation, by exchange."""
        out = []
        if self.scene.needs_h:
            out.append("smoothing ghosts: pos")
        if any("neighbours" in e.stages() for e in self.effects):
            out.append("density ghosts: pos, mass, h, vel"
                       + (", u" if self.scene.conductivity is not None else ""))
            if self._refresh_fields:
                out.append("refresh: " + ", ".join(self._refresh_fields))
            if self.integrator.block:
                out.append("block steps: step lengths to the ghosts, the limiter's minima "
                           "back to their owners")
        if self.scene.gravity is not None:
            out.append("gravity: top-leaf moments, pruned subtrees"
                       if self.scene.gravity.method == "tree" else "gravity: all pos, mass")
        return out

    # ---- geometry -------------------------------------------------------
    def wrap_periodic(self, pos: np.ndarray) -> None:
        for k in range(3):
            if self.period[k] > 0:
                pos[:, k] = self.box_lo[k] + np.mod(pos[:, k] - self.box_lo[k], self.period[k])

    def _key_box(self) -> tuple[np.ndarray, float]:
        """A cube every rank agrees on: the periodic box, or the bounding box."""
        pos = self.store["pos"]
        lo = np.array([self.domain.min(float(pos[:, k].min(initial=np.inf))) for k in range(3)])
        hi = np.array([self.domain.max(float(pos[:, k].max(initial=-np.inf))) for k in range(3)])
        for k in range(3):
            if self.period[k] > 0:
                lo[k], hi[k] = self.box_lo[k], self.box_lo[k] + self.period[k]
        size = float(np.max(hi - lo))
        size = size * (1.0 + 1e-12) if size > 0 else 1.0
        return lo, size

    def sort_and_build(self) -> None:
        """Canonical order (Morton key, id), the domains of this step (particles
        migrate to their rank) and the tree topology (collective)."""
        with self.timers("tree"):
            lo, size = self._key_box()
            self.ctx.length_scale = size
            keys = self._sorted_keys(lo, size)
            if self.domain.size > 1:
                dest = self.decomp.update(keys, self.store["cost"])
                if self.decomp.migrated:
                    self._migrate(dest)
                    keys = self._sorted_keys(lo, size)
            else:
                self.decomp.update(keys, self.store["cost"])
            self.keys = keys
            own_top, firsts, ends = self.decomp.own_top_leaves(keys)
            forest, roots = build_forest(keys, self.store["pos"], firsts, ends, self.leaf_size)
            if self.scene.gravity is not None and not self.scene.needs_h:
                forest.hmax[:] = 0.0
            ctx = self.ctx
            ctx.forest, ctx.roots, ctx.own_top, ctx.keys = forest, roots, own_top, keys
            self._leave_work()

    def _sorted_keys(self, lo: np.ndarray, size: float) -> np.ndarray:
        keys = morton_keys(self.store["pos"], lo, size)
        order = sort_order(keys, self.store["id"])
        self.store.permute(order)
        return keys[order]

    def _migrate(self, dest: np.ndarray) -> None:
        """Send every particle to the rank that owns its key (Alltoallv)."""
        dom = self.domain
        order = np.argsort(dest, kind="stable")
        counts = np.bincount(dest, minlength=dom.size).astype(np.int64)
        recv = dom.alltoall_counts(counts)
        moved = {k: dom.alltoallv(v[order], counts, recv) for k, v in self.store.rows(
            slice(None)).items()}
        self.store = ParticleStore.from_arrays(moved)
        dom.n_own = self.store.n

    # ---- ghosts and imported nodes (several ranks) ---------------------------
    def _enter_halo(self, radius: np.ndarray | None) -> None:
        """Make ctx.store own particles plus the ghosts within ``radius`` of them
        (or, for None, every particle within a kernel support), sorted."""
        self._leave_work()
        ctx, S = self.ctx, self.store
        h = S["h"] if "h" in S else None
        with self.timers("exchange"):
            self.halo.select(ctx.forest, S["pos"], h, self.period, radius, ctx.support)
            fields = {"pos": S["pos"], "key": self.keys, "id": S["id"]}
            if radius is None:
                fields.update(mass=S["mass"], h=S["h"], vel=self._vel_own)
                if self.scene.conductivity is not None:  # the conductivity reads u_j
                    fields["u"] = self._u_own
            g = self.halo.send(fields)
            nl, n = self.halo.n_lower, S.n
            W = ParticleStore(n + self.halo.n_ghosts, S.names)
            for f in S.names:
                W[f][nl:nl + n] = S[f]
            for f in ("pos", "id", "mass", "h"):
                if f in g:
                    W[f][:nl], W[f][nl + n:] = g[f][:nl], g[f][nl:]
            keys = np.concatenate([g["key"][:nl], self.keys, g["key"][nl:]])
        with self.timers("tree"):
            ctx.tree = build_tree(keys, W["pos"], self.leaf_size)
        ctx.store, ctx.lo, ctx.hi = W, nl, nl + n
        self._in_work = True
        ctx.set_targets()
        if "vel" in g:
            ctx.vel = np.concatenate([g["vel"][:nl], self._vel_own, g["vel"][nl:]])
        if "u" in g:
            ctx.u = np.concatenate([g["u"][:nl], self._u_own, g["u"][nl:]])
        elif self._u_own is not None:
            ctx.u = np.concatenate([np.zeros(nl), self._u_own, np.zeros(self.halo.n_ghosts - nl)])
        self.domain.exchange_counts["ghosts"] = self.halo.n_ghosts

    def _refresh_ghosts(self) -> None:
        """Send the ghosts the values the density-to-switch stages gave them."""
        ctx = self.ctx
        names = [f for f in self._refresh_fields if f in ctx.store]
        if not self._in_work or not names:
            return
        with self.timers("exchange"):
            g = self.halo.send({f: ctx.store[f][ctx.own] for f in names})
            for f in names:
                ctx.store[f][:ctx.lo], ctx.store[f][ctx.hi:] = g[f][:ctx.lo], g[f][ctx.lo:]

    def _leave_work(self) -> None:
        """Copy the own rows of a work store back and point the context at the store."""
        ctx, S = self.ctx, self.store
        if self._in_work:
            for f in S.names:
                S[f][...] = ctx.store[f][ctx.lo:ctx.hi]
            self._in_work = False
        ctx.store, ctx.lo, ctx.hi = S, 0, S.n
        ctx.set_targets()
        ctx.tree = ctx.forest
        if self._vel_own is not None:
            ctx.vel, ctx.u = self._vel_own, self._u_own

    def _essential_tree(self, pos, mass, hg, aold, walk):
        with self.timers("exchange"):
            t = self.gravity_exchange.build(self.decomp.top, self.ctx.forest, self.ctx.own_top,
                                            self.ctx.roots, pos, mass, hg, aold, walk)
        self.domain.exchange_counts["imported nodes"] = t.imported_nodes
        self.domain.exchange_counts["imported particles"] = t.imported_particles
        return t

    def _gather_all(self, pos, mass, hg):
        with self.timers("exchange"):
            return (self.domain.allgatherv(pos), self.domain.allgatherv(mass),
                    self.domain.allgatherv(hg), self.domain.owned_offset())

    # ---- one force evaluation --------------------------------------------
    def evaluate(self, vel: np.ndarray, u: np.ndarray | None,
                 active: np.ndarray | None = None) -> None:
        """All stages at the current positions, with velocities (and u) at the force
        time, for every own particle or (block time steps) the own rows ``active``:
        the others keep their values and serve only as neighbours and sources."""
        ctx = self.ctx
        self._vel_own, self._u_own = vel, u
        ctx.active = active
        ctx.active_mask = None
        if active is not None:
            ctx.active_mask = np.zeros(self.store.n, np.uint8)
            ctx.active_mask[active] = 1
        self._leave_work()
        with self.timers("tree"):
            ctx.forest.refit(self.store["pos"])
        ctx.cost = np.zeros(self.store.n, np.int64)
        accumulated = {f for e in self.effects for f in getattr(e, "accumulates", ())}
        for name in accumulated:
            self.store[name][ctx.rows] = 0.0
        for e in self.effects:
            e.prepare(ctx)
        hydro = any("neighbours" in e.stages() for e in self.effects)
        for stage in STAGE_ORDER:
            if ctx.distributed and hydro and stage == "neighbours":
                self._enter_halo(None)
            if ctx.distributed and stage == "force":
                self._refresh_ghosts()
            for e in self.effects:
                fn = e.stages().get(stage)
                if fn is not None:
                    with self.timers(STAGE_TIMER[stage]):
                        fn(ctx)
                        ctx.put_back()
        self._leave_work()
        self.store["cost"][ctx.rows] = 1 + ctx.cost[ctx.rows]
        ctx.evaluated = True

    # ---- time step ------------------------------------------------------
    def particle_timesteps(self) -> dict[str, np.ndarray]:
        """Each criterion's largest stable step for every own particle (after an
        evaluation): the effects' own (Courant, gravity, ...), force and cooling."""
        s, own, ip = self.store, self.domain.owned, self.scene.integrator
        n = own.stop - own.start
        out = {}
        for e in self.effects:
            dt = e.timesteps(self.ctx)
            scalar = e.timestep(self.ctx) if dt is None else None
            if dt is not None or scalar < math.inf:  # an effect may only give one number
                out[e.name] = dt if dt is not None else np.full(n, scalar)
        if "h" in s:
            out["force"] = force_dts(s["h"][own], s["acc"][own], ip.force_factor)
        if self.scene.energy_equation:
            out["cooling"] = cooling_dts(s["u"][own], s["du"][own], ip.energy_factor)
        return out

    def timestep(self) -> float:
        ip = self.scene.integrator
        dts = [float(v.min(initial=math.inf)) for v in self.particle_timesteps().values()]
        dt = self.domain.min(min(dts, default=math.inf))
        if ip.dt_max > 0:
            dt = min(dt, ip.dt_max)
        if self.dt_next > 0:
            dt = min(dt, self.dt_next)
        return dt

    def check_dt(self, dt: float) -> None:
        """Stop with a diagnosis (and a diagnostic snapshot) when dt is below dt_min."""
        if not dt >= self.scene.integrator.dt_min:
            snap = self.output.diagnostic_snapshot("dt_collapse")
            raise RunError(self.output.dt_collapse_message(dt, snap))

    # ---- minima over neighbours (the block-step limiter) --------------------
    def _lists_effect(self):
        return next((e for e in self.effects if "neighbours" in e.stages()), None)

    def _with_ghosts(self, values: np.ndarray) -> np.ndarray:
        """Own-row values followed into the rows of the last work store (own + ghosts)."""
        if not self.ctx.distributed:
            return values
        with self.timers("exchange"):
            g = self.halo.send({"v": values})["v"]
        nl = self.halo.n_lower
        return np.concatenate([g[:nl], values, g[nl:]])

    def _group_min(self, values: np.ndarray) -> np.ndarray:
        """Without neighbour lists (gravity only), a particle's neighbours are its
        gravity walk group (at most GRAVITY_GROUP particles, never cut by a rank
        boundary): the smallest of ``values`` over each own particle's group."""
        f = self.ctx.forest
        groups = walk_groups(f.leaf, f.start, f.end, f.next, 0, self.store.n, GRAVITY_GROUP)
        if groups.shape[0] == 0:
            return values.copy()
        return np.repeat(np.minimum.reduceat(values, groups[:, 0]), groups[:, 1] - groups[:, 0])

    def neighbour_min(self, values: np.ndarray) -> np.ndarray:
        """For every own particle the smallest of ``values`` (int64 per own row) over
        its neighbours and itself, from fresh lists of all own particles (collective)."""
        lists = self._lists_effect()
        if lists is None:
            return self._group_min(values)
        ctx = self.ctx
        ctx.active = ctx.active_mask = None
        self._vel_own = self.store["vel"]
        self._u_own = self.store["u"] if "u" in self.store else None
        self._leave_work()
        if ctx.distributed:
            self._enter_halo(None)
        ctx.cost = np.zeros(self.store.n, np.int64)
        with self.timers("neighbours"):
            lists.neighbours(ctx)
        self._leave_work()
        return self.list_min(values)

    def list_min(self, values: np.ndarray) -> np.ndarray:
        """For each target of the last force evaluation the smallest of ``values``
        (int64 per own row) along its neighbour list (collective)."""
        if self._lists_effect() is None:
            return self._group_min(values)[self.ctx.targets]
        return list_minimum(self.ctx.nbr_off, self.ctx.nbr_idx, self._with_ghosts(values))

    def scatter_min(self, values: np.ndarray) -> np.ndarray:
        """The reverse: for each own particle the smallest ``values[t]`` of the targets t
        of the last evaluation whose lists hold it, TICKS where none does (collective)."""
        from parsph.integrate.block import TICKS

        ctx, n = self.ctx, self.store.n
        if self._lists_effect() is None:
            work = np.full(n, TICKS, np.int64)
            work[ctx.targets] = values
            return self._group_min(work)
        nl = self.halo.n_lower if ctx.distributed else 0
        work = np.full(n + (self.halo.n_ghosts if ctx.distributed else 0), TICKS, np.int64)
        np.minimum.at(work, ctx.nbr_idx, np.repeat(values, np.diff(ctx.nbr_off)))
        own = work[nl:nl + n].copy()
        if ctx.distributed:
            with self.timers("exchange"):
                self.halo.reduce_min(np.concatenate([work[:nl], work[nl + n:]]), own)
        return own

    # ---- the run --------------------------------------------------------
    def initialise(self) -> float:
        """Sort, evaluate forces at t = 0 and write the first outputs; returns wall time."""
        t0 = time.perf_counter()
        self.sort_and_build()
        self.evaluate(self.store["vel"], self.store["u"] if self.scene.energy_equation else None)
        wall = time.perf_counter() - t0
        for e in self.effects:
            e.start(self.ctx)
        self.output.start(first_eval_seconds=wall)
        return wall

    def step(self) -> float:
        """One accepted step (Heun may retry); returns its dt."""
        self.timers.start_step()
        t_stop = self.output.next_stop(self.t)
        it = self.integrator
        if it.block:
            dt = it.cycle(self, t_stop - self.t)
            done = (it.updates, it.substeps, it.woken)
        else:
            while True:
                dt = min(self.timestep(), t_stop - self.t)
                self.check_dt(dt)
                self.sort_and_build()
                accepted, suggestion = it.step(self, dt)
                self.dt_next = suggestion
                if accepted:
                    break
            done = (self.store.n * it.evaluations_per_step, it.evaluations_per_step, 0)
        for key, v in zip(("updates", "evaluations", "woken"), done):
            self.work[key] += v
        self.last_updates = done[0]
        dom = self.domain
        dom.exchange_counts["migrated"] = self.decomp.migrated
        for k, v in dom.exchange_counts.items():
            dom.exchange_totals[k] = dom.exchange_totals.get(k, 0) + v
        self.t = self.t + dt if t_stop - self.t - dt > 1e-12 * max(abs(t_stop), 1.0) else t_stop
        self.step_count += 1
        self.dt_history.append(dt)
        if self._fault == (self.domain.rank, self.step_count):
            raise RuntimeError(f"injected fault on rank {self.domain.rank} at step "
                               f"{self.step_count} (PARSPH_FAULT_RAISE)")
        if not it.block:  # a cycle calls them after each substep
            for e in self.effects:
                e.after_step(self.ctx, dt)
        self.check_finite()
        return dt

    def check_finite(self) -> None:
        """Stop with a diagnosis and a diagnostic snapshot at the first non-finite value."""
        s, own = self.store, self.domain.owned
        bad = None
        for name in ("pos", "vel", "acc", "h", "rho", "u"):
            if name in s:
                arr = s[name][own]
                ok = np.isfinite(arr) if arr.ndim == 1 else np.isfinite(arr).all(axis=1)
                if not ok.all():
                    i = int(np.flatnonzero(~ok)[0])
                    bad = (name, int((~ok).sum()), int(s["id"][own][i]),
                           s["pos"][own][i].tolist(), float(s["h"][own][i]) if "h" in s else 0.0)
                    break
        found = [b for b in self.domain.allgather(bad) if b is not None]
        if found:
            name = found[0][0]
            count = sum(b[1] for b in found if b[0] == name)
            snap = self.output.diagnostic_snapshot("non_finite")
            raise RunError(self.output.non_finite_message(found[0], count, snap))

    # ---- checkpoints -----------------------------------------------------
    def checkpoint_state(self) -> dict:
        """The run state, the same on every rank (collective: effect shares are summed)."""
        effects = {e.name: {k: float(self.domain.sum(float(v))) for k, v in e.state().items()}
                   for e in self.effects}
        return {"t": self.t, "step_count": self.step_count, "dt_next": self.dt_next,
                "dt_history": self.dt_history, "output": self.domain.bcast(self.output.state()),
                "effects": effects}

    @classmethod
    def from_checkpoint(cls, path, comm=None, out_dir=None, sets=None, quiet=False) -> "Simulation":
        """A simulation continuing from a checkpoint, on any number of ranks."""
        from parsph.io.checkpoint import read_checkpoint
        from parsph.scene import apply_overrides, build_scene

        dom = Domain(comm)
        source, state, fields = read_checkpoint(path, part=(dom.rank, dom.size))
        scene = build_scene(apply_overrides(source, sets or []))
        n = fields["pos"].shape[0]
        fields.setdefault("cost", np.ones(n, np.int64))  # load-balance weights: any will do
        names = [k for k in fields]
        store = ParticleStore(n, names)
        for k, v in fields.items():
            store[k] = v
        sim = cls(scene, comm=comm, out_dir=out_dir if out_dir is not None else Path(path).parent,
                  quiet=quiet, store=store, overwrite=True, store_is_share=True)
        sim.store.keep_only(sim.fields)
        missing = set(sim.fields) - set(names)
        if scene.integrator.block_levels > 0:  # switching to block steps at a restart
            missing -= sim._start_block_state(missing)
        if missing:
            raise RunError(f"checkpoint '{path}' lacks the fields {sorted(missing)} that the "
                           "(overridden) scene needs")
        sim.t, sim.step_count, sim.dt_next = state["t"], state["step_count"], state["dt_next"]
        sim.dt_history = list(state["dt_history"])
        for e in sim.effects:
            totals = state["effects"].get(e.name, {})
            e.set_state({k: v if sim.domain.is_root else 0.0 for k, v in totals.items()})
        sim.output.set_state(state["output"], restart_from=Path(path))
        sim.ctx.evaluated = True
        sim.restarted = True
        return sim

    def _start_block_state(self, missing: set) -> set:
        """The block-step fields a checkpoint of a global-step run lacks: the step
        ticks (set at every cycle start), div v (0 until the first evaluation) and
        the gravitational work m v . a_grav. Returns the names it added."""
        added = missing & {"tick_begin", "tick_end", "divv", "curlv", "wgrav"}
        for name in added:
            self.store.add(name)
        if "wgrav" in added:
            s = self.store
            s["wgrav"] = s["mass"] * np.einsum("ij,ij->i", s["vel"], s["agrav"])
        return added

    # ---- the run --------------------------------------------------------
    def run(self) -> RunResult:
        """Initialise (unless restarted) and advance to t_end, max_steps or a signal."""
        wall0 = time.perf_counter()
        if not self.restarted:
            self.initialise()
        else:
            self.output.start(first_eval_seconds=0.0)
        try:
            n_updates, stopped = self.advance()
        except BaseException:
            self.output.close(final_snapshot=False)  # no collectives: a rank may have failed alone
            raise
        self.output.close()
        wall = time.perf_counter() - wall0
        steps_s = self.output.step_seconds
        rate = n_updates / steps_s if steps_s > 0 else math.nan
        self.output.summary(wall, rate)
        return RunResult(self.step_count, self.t, wall, rate, list(self.dt_history), stopped)

    def advance(self) -> tuple[int, str]:
        """The step loop; returns (particle updates, why it stopped)."""
        import signal

        rp = self.scene.run
        n_updates = 0
        caught = []
        handlers = {}
        for sig in (signal.SIGTERM, signal.SIGUSR1):
            try:
                handlers[sig] = signal.signal(sig, lambda signum, frame: caught.append(signum))
            except ValueError:  # not the main thread: no signal handling
                pass
        try:
            while self.t < rp.t_end * (1 - 1e-12) and not (rp.max_steps and
                                                           self.step_count >= rp.max_steps):
                step_t0 = time.perf_counter()
                self.step()
                n_updates += self.last_updates
                self.output.after_step(time.perf_counter() - step_t0)
                if self.domain.any(bool(caught)):
                    path = self.output.checkpoint()
                    self.output.log(f"parsph: signal received: checkpoint {path} written at step "
                                    f"{self.step_count}, t = {self.t:.6g}; continue with "
                                    f"'parsph run --restart {path}'")
                    self.output.write_status("signal", path)
                    return n_updates, "signal"
                if self.output.checkpoint_due():
                    self.output.checkpoint()
        finally:
            for sig, h in handlers.items():
                signal.signal(sig, h)
        self.output.write_status("end", None)
        return n_updates, "end"
