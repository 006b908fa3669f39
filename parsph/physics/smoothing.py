"""Smoothing lengths: the thesis's exact k-th-neighbour h, or the iterative update.

exact:      h_i = d_NN(i) / 2 (cubic spline support 2h reaches exactly the
            N_N-th nearest other particle). For the Gaussian kernel the
            spline-equivalent h is converted by equating the kernels at the
            origin (pi^(-1/6) in 3D), as the thesis does.
iterative:  h_new = h_old (1 + (N_N / N_i)^(1/d)) / 2, with N_i the number of
            other particles within 2 h_old: one update per step, so h lags
            the flow (the effect the thesis warns about).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from parsph.effects import Effect
from parsph.tree.search import count_within, group_kth_distance, kth_neighbour_distance

#: h is never below this fraction of the particle set's size (coincident particles): far
#: below the Morton key resolution (2^-21 of it), so it never binds a resolved particle
H_FLOOR = 1e-9


def exact_h(pos, targets, n_neigh, tree, period, h_factor: float, h_min: float,
            h_guess: np.ndarray | None = None, ctx=None) -> np.ndarray:
    """Exact k-th-neighbour smoothing lengths of ``targets``.

    With ``h_guess`` (last step's h) the search starts from a radius a little
    beyond the old kernel support, which is exact and much cheaper than the
    heap search used on the first call."""
    d = np.empty(targets.size)
    if h_guess is None:
        kth_neighbour_distance(pos, targets, n_neigh, tree.start, tree.end, tree.next, tree.leaf,
                               tree.box_lo, tree.box_hi, period, d)
    else:
        lo, hi = ctx.domain.lo, ctx.domain.hi
        while group_kth_distance(pos, lo, hi, n_neigh, 2.1 * h_guess / h_factor, tree.start,
                                 tree.end, tree.next, tree.leaf, tree.box_lo, tree.box_hi, period,
                                 d, ctx.cand_buffer) < 0:
            ctx.grow_candidates()
    return np.maximum(0.5 * h_factor * d, h_min)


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
        # an empty kernel doubles h (the formula's limit is infinite growth)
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
    writes = {"smoothing": ("h",)}

    def __init__(self, scene) -> None:
        from parsph.kernels import gaussian_h_factor

        self.scene = scene
        hp = scene.hydro
        self.method = hp.h_method if hp is not None else "exact"
        self.name = f"smoothing.{self.method}"
        self.n_neigh = scene.n_neigh
        self.h_min = hp.h_min if hp is not None else 0.0
        # exact h is defined for the spline's support 2h; the Gaussian is scaled
        self.h_factor = gaussian_h_factor(scene.domain.dim) if hp is not None and \
            hp.kernel == "gaussian" else 1.0

    def stages(self):
        return {"smoothing": self.smoothing}

    def smoothing(self, ctx) -> None:
        s, t = ctx.store, ctx.targets
        own = ctx.domain.owned
        if self.method == "exact" or not ctx.evaluated:
            guess = s["h"][own] if ctx.evaluated else None
            s["h"][own] = exact_h(s["pos"], t, self.n_neigh, ctx.tree, ctx.period,
                                  self.h_factor, self.h_min, guess, ctx)
        else:
            s["h"][own] = iterative_h(s["pos"], t, s["h"][own], self.n_neigh,
                                      self.scene.domain.dim, ctx.tree, ctx.period,
                                      self.h_factor, self.h_min)
        # degenerate sets: coincident particles have d_NN = 0, and a lone particle has
        # no neighbour at all; keep h positive so that everything stays finite
        h = s["h"][own]
        if ctx.domain.n_total() == 1:
            h[:] = max(ctx.length_scale, self.h_min)
        else:
            np.maximum(h, H_FLOOR * ctx.length_scale, out=h)
