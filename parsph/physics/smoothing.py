"""Smoothing lengths: the thesis's exact k-th-neighbour h, or the iterative update.

exact:      h_i = d_NN(i) / 2 (cubic spline support 2h reaches exactly the
            N_N-th nearest other particle). For the Gaussian kernel the
            spline-equivalent h is converted by equating the kernels at the
            origin (pi^(-1/6) in 3D), as the thesis does.
iterative:  h_new = h_old (1 + (N_N / N_i)^(1/d)) / 2, with N_i the number of
            other particles within 2 h_old: one update per step, so h lags
            the flow (the effect the thesis warns about).
gradh:      h_i = eta (m_i / rho_i)^(1/d) solved with the density
            (``[hydro] formulation = "gradh"``, parsph.physics.gradh), started
            from the exact h at the first evaluation and from the last h after.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from parsph.effects import Effect
from parsph.tree.groups import ALL_ROWS, NO, YES
from parsph.tree.kept_pairs import GROW, KeptPairs, group_kth_keeping, group_kth_keeping_threaded
from parsph.tree.search import (count_within, group_kth_distance, group_kth_distance_threaded,
                                kth_neighbour_distance)
from parsph.tree.selection import GUESS_MARGIN

#: h is never below this fraction of the particle set's size (coincident particles): far
#: below the Morton key resolution (2^-21 of it), so it never binds a resolved particle
H_FLOOR = 1e-9


def kth_distances(pos, lo, hi, kk, tree, period, guess: np.ndarray | None, ctx) -> np.ndarray:
    """Distances from particles lo..hi-1 to their kk-th nearest other particle
    among the rows of ``pos`` (inf where those rows hold fewer than kk others).

    With ``guess`` (radii near the answer: last step's support) one gather per
    tree group serves its particles, which is exact and much cheaper than the
    heap search used without it."""
    d = np.zeros(hi - lo)  # block steps: rows of groups without active particles stay 0
    if guess is not None and ctx.keep_pairs and _kept_distances(pos, lo, hi, kk, guess, ctx, d):
        return d
    if guess is None:
        kth_neighbour_distance(pos, np.arange(lo, hi), kk, tree.start, tree.end, tree.next,
                               tree.leaf, tree.box_lo, tree.box_hi, period, d)
    else:
        while ctx.run_kernel(group_kth_distance, group_kth_distance_threaded, pos, lo, hi, kk,
                             guess, tree.start, tree.end, tree.next, tree.leaf, tree.box_lo,
                             tree.box_hi, period, d, ctx.cand_buffer, ctx.active_mask) < 0:
            ctx.grow_candidates()
    return d


def _kept_distances(pos, lo, hi, kk, guess, ctx, d) -> bool:
    """The k-th distances into d by the search that keeps its candidate pairs for the
    neighbour lists (ctx.kept); False when it does not run (see ``ctx.kept_pause``)."""
    if ctx.kept_pause > 0:
        ctx.kept_pause -= 1
        return False
    tree, h = ctx.tree, ctx.store["h"]
    tree.set_hmax(h)
    kept = ctx.kept_buffers = (ctx.kept_buffers or KeptPairs(hi - lo)).fit(hi - lo)
    # skin lists: one rank's rows without ghosts, every row updated (a block step's
    # substep updates a few rows, and a build gathers for all of them)
    skin = lo == 0 and pos.shape[0] == hi and ctx.active_mask.size == 0 and \
        _skin_distances(pos, kk, guess, ctx, d, kept)
    while not skin:
        m = ctx.run_kernel(group_kth_keeping, group_kth_keeping_threaded, pos, h, lo, hi, kk,
                           guess, 0.5 * ctx.support, GROW, ctx.reach - 1.0, tree.start,
                           tree.end, tree.next, tree.leaf, tree.box_lo, tree.box_hi, tree.hmax,
                           ctx.period, d, ctx.cand_buffer, ctx.active_mask, kept.kstart,
                           kept.kend, kept.kidx, kept.kd2, 0.0, YES)
        if m >= 0:
            break
        if m == -3:
            return False
        if m == -1:
            kept.grow()
        else:
            ctx.grow_candidates()
    kept.hp = h[lo:hi].copy()
    ctx.kept = kept
    return True


def _skin_distances(pos, kk, guess, ctx, d, kept) -> bool:
    """The k-th distances into d and the kept pairs into ``kept`` from the skin lists of
    one rank's rows (:mod:`parsph.tree.skin_lists`), built afresh when they no longer
    hold; False when they do not serve (they pause after lists that did not pay)."""
    from parsph.tree.skin_lists import SkinLists, kth_from_skin, kth_from_skin_threaded

    skin = ctx.skin_lists = ctx.skin_lists or SkinLists()
    if ctx.reach > 2.0:  # the skin's bound needs a pair reach that grows with both h
        return False
    if skin.pause > 0:
        skin.pause -= 1
        return False
    tree, h, ids = ctx.tree, ctx.store["h"], ctx.store["id"]
    params = (kk, 0.5 * ctx.support, ctx.reach - 1.0)
    rows = skin.holds(ids, pos, h, guess, ctx.period, params)
    if rows is None:
        skin.retire()
        if skin.pause or not _build_skin(pos, kk, guess, ctx, skin, params):
            return False
        rows = skin.rows_now(ids)
    while True:
        m = ctx.run_kernel(kth_from_skin, kth_from_skin_threaded, pos, h, kk, guess,
                           params[1] * GROW, params[2], skin.vstart, skin.vend, skin.vidx,
                           rows[1], rows[0], ctx.period, d, kept.kstart, kept.kend, kept.kidx,
                           kept.kd2, tree.start, tree.end, tree.next, tree.leaf, tree.box_lo,
                           tree.box_hi)
        if m >= 0:
            skin.served += 1
            return True
        kept.grow()


def _build_skin(pos, kk, guess, ctx, skin, params) -> bool:
    """Build the skin lists of every row with the group search that keeps pairs (its
    reach grown by the skin, no k-th distances); False if it cannot serve."""
    from parsph.tree.skin_lists import PAUSE, SIGMA, XI

    tree, h, n = ctx.tree, ctx.store["h"], pos.shape[0]
    row_of_id = skin.id_table(ctx.store["id"])
    if row_of_id is None:  # ids that cannot map the rows: not now
        skin.pause = PAUSE
        return False
    vstart, vend, vidx, no_d2 = skin.buffers(n)
    while True:
        m = ctx.run_kernel(group_kth_keeping, group_kth_keeping_threaded, pos, h, 0, n, kk,
                           (1.0 + SIGMA) * guess, params[1], (1.0 + SIGMA) * GROW, params[2],
                           tree.start, tree.end, tree.next, tree.leaf, tree.box_lo, tree.box_hi,
                           tree.hmax, ctx.period, np.empty(n), ctx.cand_buffer, ALL_ROWS,
                           vstart, vend, vidx, no_d2, 0.5 * XI, NO)
        if m == -3:
            return False
        if m >= 0:
            skin.keep_build(row_of_id, ctx.store["id"], pos, h, guess, vstart, vend, vidx,
                            params)
            return True
        if m == -1:
            vstart, vend, vidx, no_d2 = skin.buffers(n, 2 * vidx.size)
        else:
            ctx.grow_candidates()


def iterative_h(pos, targets, h_old, n_neigh, dim, tree, period, h_factor: float,
                h_min: float) -> np.ndarray:
    """One iterative update h_new = h_old (1 + (N_N/N_i)^(1/d)) / 2 of ``targets``."""
    counts = np.empty(targets.size, np.int64)
    # neighbours counted inside the spline-equivalent support 2 h / h_factor
    count_within(pos, targets, 2.0 * h_old / h_factor, tree.start, tree.end, tree.next, tree.leaf,
                 tree.box_lo, tree.box_hi, period, counts)
    return np.maximum(_iterate(h_old, counts, n_neigh, dim), h_min)


@njit(cache=True)
def _iterate(h_old, counts, n_neigh, dim):
    out = np.empty(h_old.size)
    for t in range(h_old.size):
        # an empty kernel takes ratio 2, so h grows by 1.5 (the formula's limit is infinite growth)
        ratio = 2.0 if counts[t] == 0 else (n_neigh / counts[t]) ** (1.0 / dim)
        out[t] = h_old[t] * 0.5 * (1.0 + min(ratio, 3.0))
    return out


class SmoothingLength(Effect):
    """Effect ``smoothing.<method>``: h of every particle, from [hydro] (or,
    in a gravity-only scene with kernel softening, from [gravity]'s n_neigh).
    No density is computed here."""

    table = "hydro"
    fields = ("h",)
    reads = ("pos",)
    neighbour_reads = ("pos",)
    writes = {"smoothing": ("h",)}

    def __init__(self, scene) -> None:
        from parsph.kernels import gaussian_h_factor

        self.scene = scene
        hp = scene.hydro
        self.method = hp.h_method if hp is not None else "exact"
        if scene.gradh:
            self.method = "gradh"
        self.name = f"smoothing.{self.method}"
        self.n_neigh = scene.n_neigh
        self.h_min = hp.h_min if hp is not None else 0.0
        # exact h is defined for the spline's support 2h; the Gaussian is scaled
        self.h_factor = gaussian_h_factor(scene.domain.dim) if hp is not None and \
            hp.kernel == "gaussian" else 1.0
        if self.method == "gradh":
            from parsph.kernels import KERNEL_CODES, kernel_norm
            from parsph.physics.gradh import TOLERANCE, check_eta, eta_of

            dim = scene.domain.dim
            self.eta = eta_of(self.n_neigh, dim, self.h_factor)
            kernel = KERNEL_CODES[hp.kernel if hp is not None else "cubic"]
            check_eta(self.eta, dim, kernel_norm(kernel, dim), self.n_neigh)
            self.h_tolerance = hp.h_tolerance if hp is not None else TOLERANCE

    def stages(self):
        return {"smoothing": self.smoothing}

    def smoothing(self, ctx) -> None:
        ctx.kept = None  # kept pairs live for one evaluation
        s, own = ctx.store, ctx.own
        kk = min(self.n_neigh, ctx.domain.n_total() - 1)
        if self.method == "gradh" and kk > 0:
            h = self._grad_h(ctx, kk)
        elif self.method != "iterative" or not ctx.evaluated:
            # last step's support, GUESS_MARGIN wider: its k-th distance is near that
            guess = 2.0 * GUESS_MARGIN * s["h"][own] / self.h_factor if ctx.evaluated else None
            d = self._settled_distances(ctx, kk, guess)
            if ctx.active is not None:
                d = d[ctx.active]
            h = np.maximum(0.5 * self.h_factor * d, self.h_min)
        else:
            radius = 2.0 * s["h"][own] / self.h_factor
            if ctx.distributed:
                ctx.enter_halo(radius)
            s, own = ctx.store, ctx.own
            h = iterative_h(s["pos"], ctx.targets, s["h"][ctx.targets], self.n_neigh,
                            self.scene.domain.dim, ctx.tree, ctx.period, self.h_factor,
                            self.h_min)
        # degenerate sets: coincident particles have d_NN = 0, and a lone particle has
        # no neighbour at all; keep h positive so that everything stays finite
        if kk <= 0:
            h[:] = max(ctx.length_scale, self.h_min)
        else:
            np.maximum(h, H_FLOOR * ctx.length_scale, out=h)
        ctx.out("h")[:] = h

    def _grad_h(self, ctx, kk) -> np.ndarray:
        """h solved with the density, from the last h (the exact h the first time)."""
        from parsph.physics.gradh import grad_h

        if ctx.evaluated:
            h0 = ctx.store["h"][ctx.targets]
        else:
            d = self._settled_distances(ctx, kk, None)
            h0 = 0.5 * self.h_factor * (d if ctx.active is None else d[ctx.active])
        h = grad_h(ctx, h0, self.eta, self.h_tolerance, self.scene.domain.dim)
        return np.maximum(h, self.h_min)

    def _settled_distances(self, ctx, kk, guess):
        """Exact k-th-neighbour distances of the own particles. On several ranks,
        ghosts within a radius R_i of each particle are imported first; the
        local answer d_i is exact when d_i <= R_i (every closer particle is
        present), and otherwise an upper bound, which becomes R_i for a second
        round. Without a guess, R_i is the distance among own particles alone,
        an upper bound, so one round settles all."""
        if not ctx.distributed:
            return kth_distances(ctx.store["pos"], ctx.lo, ctx.hi, kk, ctx.tree, ctx.period,
                                 guess, ctx)
        radius = guess
        if radius is None:
            radius = kth_distances(ctx.store["pos"], ctx.lo, ctx.hi, kk, ctx.tree, ctx.period,
                                   None, ctx)
        while True:
            ctx.enter_halo(radius)
            d = kth_distances(ctx.store["pos"], ctx.lo, ctx.hi, kk, ctx.tree, ctx.period,
                              None if guess is None else radius, ctx)
            unsettled = d > radius
            if not ctx.domain.any(bool(unsettled.any())):
                return d
            radius = np.where(unsettled, d, radius)
