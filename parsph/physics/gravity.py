"""The self-gravity effect (``gravity.tree`` / ``gravity.direct``): its
parameters, the walk or direct sum per evaluation, the gravitational time
step and the potential energy, also integrated in time.

The kernels live beside it: the force laws and node moments in
:mod:`parsph.physics.gravity_laws`, the tree walk and direct summation in
:mod:`parsph.physics.gravity_sums`. Their names are re-exported here for
callers that import them from this module.
"""
from __future__ import annotations

import numpy as np

from parsph.effects import Effect
from parsph.physics.gravity_laws import (GAUSS_H, GAUSS_KERNEL, KERNEL, NONE, PLUMMER,  # noqa: F401
                                         SOFTENING_CODES, combine_children, combine_top,
                                         node_moments, softened, softening_code, walk_h)
from parsph.physics.gravity_sums import (GEOMETRIC, RELATIVE, accepts,  # noqa: F401
                                         direct_gravity, multipoles_serve, tree_gravity,
                                         tree_gravity_threaded)
from parsph.tree.groups import GROUP_SIZE  # noqa: F401  (the walk groups; still read from here)


class SelfGravity(Effect):
    """Effect ``gravity.<method>``: accelerations and potentials; the softened
    potential energy Omega = 1/2 sum m_i phi_i, and Omega integrated in time
    by dOmega/dt = -sum m_i v_i . a_grav,i (the thesis's check of total energy
    when h varies)."""

    table = "gravity"
    reads = ("pos", "mass", "h")

    def __init__(self, scene) -> None:
        self.scene = scene
        self.p = p = scene.gravity
        self.name = f"gravity.{p.method}"
        # kernel softening follows the density kernel: the Gaussian's own law
        self.soft = softening_code(p.softening, scene.hydro.kernel if scene.hydro else "cubic")
        self.kernel_softening = self.soft in (KERNEL, GAUSS_KERNEL)
        # block time steps: each particle's m v . a_grav at its last step boundary
        self.block = scene.integrator.block_levels > 0
        self.fields = ("phi", "agrav") + (("wgrav",) if self.block else ())
        self.writes = {"gravity": ("phi", "agrav")}
        self.accumulates = ("acc",)
        self.omega_int = 0.0
        self.work_prev = 0.0

    def stages(self):
        return {"gravity": self.gravity}

    def kernel_h(self, ctx) -> np.ndarray:
        """The softening kernel's h (zeros without kernel softening)."""
        p, s = self.p, ctx.store
        if not self.kernel_softening:
            return np.zeros(s.n)
        if p.h_grav == "constant":
            return np.full(s.n, p.h_const)
        return np.maximum(s["h"], p.h_floor) if p.h_floor > 0 else s["h"]

    def grav_h(self, ctx) -> np.ndarray:
        """The h of the walk and of the law ``self.soft`` (half the softening support)."""
        return walk_h(self.kernel_h(ctx), self.soft)

    def gravity(self, ctx) -> None:
        p, s, own = self.p, ctx.store, ctx.own
        hg = self.grav_h(ctx)[own]
        pos, mass = s["pos"][own], s["mass"][own]
        n = pos.shape[0]
        ag = np.zeros((n, 3))
        phi = np.empty(n)
        inter = np.zeros(n, np.int64)
        if p.method == "direct":
            allpos, allmass, allhg, first = ctx.gather_all(pos, mass, hg)
            targets = first + (np.arange(n) if ctx.active is None else ctx.active)
            ag, phi, inter = ag[:targets.size], phi[:targets.size], inter[:targets.size]
            direct_gravity(allpos, allmass, allhg, targets, self.soft, p.epsilon, p.G, ag, phi)
            inter[:] = allmass.size
        else:
            crit = GEOMETRIC if p.criterion == "geometric" else RELATIVE
            aold = np.sqrt(np.einsum("ij,ij->i", s["agrav"][own], s["agrav"][own]))
            if crit == RELATIVE and not ctx.evaluated:
                # first evaluation: no |a_old| yet; a geometric walk provides it
                self._walk(ctx, pos, mass, hg, aold, 0.5, GEOMETRIC, ag, phi, inter)
                aold = np.sqrt(np.einsum("ij,ij->i", ag, ag))
                ag[:] = 0.0
            self._walk(ctx, pos, mass, hg, aold, p.theta, crit, ag, phi, inter)
            if ctx.active is not None:  # block steps: the walked groups' active rows
                ag, phi, inter = ag[ctx.active], phi[ctx.active], inter[ctx.active]
        ctx.out("phi")[:] = phi
        ctx.out("agrav")[:] = ag
        ctx.out("acc")[:] += ag
        ctx.cost[ctx.rows] += inter

    def _walk(self, ctx, pos, mass, hg, aold, theta, crit, ag, phi, inter) -> None:
        p = self.p
        t = ctx.essential_tree(pos, mass, hg, aold, (theta, crit, p.alpha, p.G,
                                                     self.kernel_softening))
        n = pos.shape[0]
        groups = t.groups
        if ctx.active_mask.size:  # block steps: walk only groups with active particles
            c = np.concatenate(([0], np.cumsum(ctx.active_mask)))
            groups = np.ascontiguousarray(groups[c[groups[:, 1]] > c[groups[:, 0]]])
        acc = np.zeros((t.pos.shape[0], 3))
        pot = np.zeros(t.pos.shape[0])
        cnt = np.zeros(t.pos.shape[0], np.int64)
        args = (t.pos, t.mass, t.hg, groups, t.start, t.end, t.next, t.leaf, t.pruned,
                t.hbox_lo, t.hbox_hi, t.M, t.com, t.Q, t.size, theta, crit, p.alpha, aold,
                p.quadrupole, self.soft, p.epsilon, p.G, acc, pot, cnt, ctx.active_mask)
        missing = ctx.run_kernel(tree_gravity, tree_gravity_threaded, *args)
        if missing:
            raise AssertionError(f"{missing} gravity walks needed tree nodes that were not "
                                 "imported (essential-tree invariant broken)")
        ag += acc[:n]
        phi[:] = pot[:n]
        inter[:] = cnt[:n]

    def timesteps(self, ctx) -> np.ndarray | None:
        """C_f sqrt(eps / |a|) with eps the softening length (gravitational h or epsilon)."""
        s, own = ctx.store, ctx.own
        if self.soft == NONE:
            return None
        eps = self.kernel_h(ctx)[own] if self.kernel_softening else np.full(own.stop - own.start,
                                                                            self.p.epsilon)
        a = np.sqrt(np.einsum("ij,ij->i", s["acc"][own], s["acc"][own]))
        with np.errstate(divide="ignore"):
            dt = np.where(a > 0, np.sqrt(eps / a), np.inf)
        return self.scene.integrator.force_factor * dt

    def _work(self, ctx, rows=None) -> np.ndarray:
        """m v . a_grav of the own particles (or of the own rows ``rows``)."""
        s = ctx.store
        rows = ctx.own if rows is None else ctx.lo + rows
        return s["mass"][rows] * np.einsum("ij,ij->i", s["vel"][rows], s["agrav"][rows])

    def start(self, ctx) -> None:
        """Omega_int(0) = Omega(0) (this rank's share; the diagnostics sum the ranks)."""
        self.omega_int = self.energies(ctx)["potential"]
        work = self._work(ctx)
        self.work_prev = float(np.sum(work))
        if self.block:
            ctx.store["wgrav"][ctx.own] = work

    def after_particle_steps(self, ctx, rows, dt) -> None:
        """The trapezoid rule per particle over each step that ended."""
        work = self._work(ctx, rows)
        self.omega_int -= float(np.sum(0.5 * dt * (ctx.store["wgrav"][ctx.lo + rows] + work)))
        ctx.store["wgrav"][ctx.lo + rows] = work

    def after_step(self, ctx, dt: float) -> None:
        """Advance the time-integrated Omega by the trapezoid rule in time."""
        work = float(np.sum(self._work(ctx)))
        self.omega_int -= 0.5 * dt * (self.work_prev + work)
        self.work_prev = work

    def state(self) -> dict:
        return {"omega_int": self.omega_int, "work_prev": self.work_prev}

    def set_state(self, state: dict) -> None:
        self.omega_int, self.work_prev = state["omega_int"], state["work_prev"]

    def energies(self, ctx) -> dict:
        s, own = ctx.store, ctx.own
        omega = 0.5 * float(np.sum(s["mass"][own] * s["phi"][own]))
        return {"potential": omega, "potential_int": self.omega_int}
