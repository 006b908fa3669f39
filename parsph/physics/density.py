"""SPH density with the pair-mean smoothing length (thesis eq. 2.2 with h_ij):

    rho_i = sum_j m_j W(r_ij, h_ij),  h_ij = (h_i + h_j) / 2,  self term included.

When a switch needs them (Balsara), the same loop also gives
    (div v)_i  = (1/rho_i) sum_j m_j (v_j - v_i) . grad_i W_ij
    (curl v)_i = (1/rho_i) sum_j m_j (v_i - v_j) x grad_i W_ij
and, for the velocity reconstruction of the viscosity, the linearly exact
velocity gradient (the matrix-corrected SPH gradient, e.g. Rosswog 2015)
    (grad v)_i = B_i M_i^-1,  B_i = sum_j m_j (v_j - v_i) (x) grad_i W_ij,
                              M_i = sum_j m_j (x_j - x_i) (x) grad_i W_ij,
exact for any linear velocity field whatever the particle order.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from parsph.effects import Effect
from parsph.kernels import kernel_dw, kernel_w
from parsph.tree.octree import pair_offset


@njit(cache=True, inline="always")
def _corrected_gradient(b, m, dim, rho, inv, out):
    """out = b m^-1 on the first ``dim`` axes: the gradient that is exact for a linear
    field. m is close to -rho * identity; where it is nearly singular (too few or
    coplanar neighbours) out falls back to the plain SPH gradient -b / rho.
    inv: 3x3 scratch."""
    out[:, :] = 0.0
    if dim == 1:
        det = m[0, 0]
    elif dim == 2:
        det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    else:
        det = (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
               - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
               + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))
    if not abs(det) > 1e-3 * rho ** dim:
        for a in range(dim):
            for c in range(dim):
                out[a, c] = -b[a, c] / rho
        return
    if dim == 1:
        inv[0, 0] = 1.0 / det
    elif dim == 2:
        inv[0, 0], inv[0, 1] = m[1, 1] / det, -m[0, 1] / det
        inv[1, 0], inv[1, 1] = -m[1, 0] / det, m[0, 0] / det
    else:
        for a in range(3):
            a1, a2 = (a + 1) % 3, (a + 2) % 3
            for c in range(3):
                c1, c2 = (c + 1) % 3, (c + 2) % 3
                inv[c, a] = (m[a1, c1] * m[a2, c2] - m[a1, c2] * m[a2, c1]) / det
    for a in range(dim):
        for c in range(dim):
            acc = 0.0
            for d in range(dim):
                acc += b[a, d] * inv[d, c]
            out[a, c] = acc


@njit(cache=True)
def density_sum(targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel, rho, divv, curlv,
                gradv):
    """rho[t] for particle targets[t], summed along its neighbour list (canonical order).

    ``vel`` None: density only (the velocity terms are compiled out). Otherwise
    divv, curlv (None or outputs) get div v and |curl v|, and gradv (None or an
    (n, 3, 3) output) the corrected gradient d v_a / d x_b."""
    _density_sum_range(0, targets.size, targets, off, idx, pos, mass, h, period, dim, norm, kernel,
                       vel, rho, divv, curlv, gradv)


@njit(cache=True, parallel=True)
def density_sum_threaded(chunks, targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel,
                         rho, divv, curlv, gradv):
    """:func:`density_sum` over ``chunks`` runs of targets served by numba threads at
    once: each target sums its own list and writes only its own rows (the same bits)."""
    n = targets.size
    for c in prange(chunks):
        _density_sum_range(c * n // chunks, (c + 1) * n // chunks, targets, off, idx, pos, mass, h,
                           period, dim, norm, kernel, vel, rho, divv, curlv, gradv)


@njit(cache=True)
def _density_sum_range(t0, t1, targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel, rho,
                       divv, curlv, gradv):
    """The loop of :func:`density_sum` over targets[t0:t1] (scratch arrays of its own)."""
    b = np.zeros((3, 3))
    m = np.zeros((3, 3))
    inv = np.zeros((3, 3))
    for t in range(t0, t1):
        i = targets[t]
        s = 0.0
        dv = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        if gradv is not None:
            b[:, :] = 0.0
            m[:, :] = 0.0
        for n in range(off[t], off[t + 1]):
            j = idx[n]
            dx, dy, dz = pair_offset(pos, i, j, period)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            hij = 0.5 * (h[i] + h[j])
            s += mass[j] * kernel_w(r, hij, dim, norm, kernel)
            if vel is not None:
                if r > 0.0:
                    g = mass[j] * kernel_dw(r, hij, dim, norm, kernel) / r
                    vx = vel[i, 0] - vel[j, 0]
                    vy = vel[i, 1] - vel[j, 1]
                    vz = vel[i, 2] - vel[j, 2]
                    dv -= g * (vx * dx + vy * dy + vz * dz)
                    cx += g * (vy * dz - vz * dy)
                    cy += g * (vz * dx - vx * dz)
                    cz += g * (vx * dy - vy * dx)
                    if gradv is not None:
                        # b = sum g v_ij (x) x_ij, m = sum g x_ij (x) x_ij: the signs of
                        # B and M above cancel in B M^-1
                        d = (dx, dy, dz)
                        v = (vx, vy, vz)
                        for a in range(3):
                            for c in range(3):
                                b[a, c] += g * v[a] * d[c]
                                m[a, c] += g * d[a] * d[c]
        rho[t] = s
        if divv is not None:
            divv[t] = dv / s
        if curlv is not None:
            curlv[t] = math.sqrt(cx * cx + cy * cy + cz * cz) / s
        if gradv is not None:
            _corrected_gradient(b, m, dim, s, inv, gradv[t])


class SPHDensity(Effect):
    """Effect ``hydro.density``: neighbour lists and density (h comes from
    :class:`parsph.physics.smoothing.SmoothingLength`)."""

    name = "hydro.density"
    table = "hydro"
    reads = ("pos", "mass")
    neighbour_reads = ("pos", "mass", "h", "vel")

    def __init__(self, scene) -> None:
        from parsph.kernels import KERNEL_CODES, SUPPORT, kernel_norm

        self.scene = scene
        p = scene.hydro
        dim = scene.domain.dim
        self.kernel = KERNEL_CODES[p.kernel]
        self.norm = kernel_norm(self.kernel, dim)
        self.support = SUPPORT[self.kernel]
        visc = scene.viscosity
        # block time steps drift rho and h of the inactive particles with div v
        self.divcurl = (visc is not None and visc.balsara) or scene.integrator.block_levels > 0
        self.gradient = visc is not None and visc.reconstruct
        extra = (("divv", "curlv") if self.divcurl else ()) + (("gradv",) if self.gradient else ())
        self.fields = ("rho",) + extra
        self.writes = {"density": ("rho",) + extra}

    def prepare(self, ctx) -> None:
        ctx.kernel, ctx.norm, ctx.support = self.kernel, self.norm, self.support

    def stages(self):
        return {"neighbours": self.neighbours, "density": self.density}

    def neighbours(self, ctx) -> None:
        from parsph.tree.neighbour_lists import (compact_lists, group_neighbour_lists,
                                                 group_neighbour_lists_threaded)

        s, tree = ctx.store, ctx.tree
        h = s["h"]
        _check_support(self.scene, ctx.period,
                       self.support * ctx.domain.max(float(h[ctx.own].max(initial=0.0))))
        tree.set_hmax(h)
        lo, hi = ctx.lo, ctx.hi
        off = np.empty(hi - lo + 1, np.int64)
        if ctx.nbr_buffer is None or ctx.nbr_buffer.size < 16 * (hi - lo):
            ctx.nbr_buffer = np.empty(max(64 * (hi - lo), 64), np.int64)
        while True:
            m = ctx.run_kernel(group_neighbour_lists, group_neighbour_lists_threaded, s["pos"], h,
                               lo, hi, self.support, tree.start, tree.end, tree.next, tree.leaf,
                               tree.box_lo, tree.box_hi, tree.hmax, ctx.period, off,
                               ctx.nbr_buffer, ctx.cand_buffer, ctx.active_mask)
            if m >= 0:
                break
            if m == -1:
                ctx.nbr_buffer = np.empty(2 * ctx.nbr_buffer.size, np.int64)
            else:
                ctx.grow_candidates()
        ctx.nbr_off, ctx.nbr_idx = off, ctx.nbr_buffer[:m]
        if ctx.active is not None:  # block steps: the lists of the active particles alone
            ctx.nbr_off, ctx.nbr_idx = compact_lists(off, ctx.nbr_buffer, ctx.active)
            m = ctx.nbr_idx.size
        ctx.pairs = m
        # the load-balance weight of each own particle
        ctx.cost[ctx.rows] += np.diff(ctx.nbr_off)

    def density(self, ctx) -> None:
        s = ctx.store
        own = ctx.own
        vel = ctx.vel if self.divcurl or self.gradient else None
        divv = ctx.out("divv") if self.divcurl else None
        curlv = ctx.out("curlv") if self.divcurl else None
        gradv = ctx.out("gradv") if self.gradient else None
        ctx.run_kernel(density_sum, density_sum_threaded, ctx.targets, ctx.nbr_off, ctx.nbr_idx,
                       s["pos"], s["mass"], s["h"], ctx.period, self.scene.domain.dim, self.norm,
                       self.kernel, vel, ctx.out("rho"), divv, curlv, gradv)


def _check_support(scene, period, reach: float) -> None:
    from parsph.errors import RunError

    for k in range(3):
        if period[k] > 0 and reach > 0.5 * period[k]:
            raise RunError(f"a kernel support ({reach:.4g}) exceeds half the periodic box along "
                           f"axis {k} ({period[k]:.4g}): use more particles or fewer neighbours")
