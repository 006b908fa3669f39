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

Grad-h SPH (``[hydro] formulation = "gradh"``, Springel & Hernquist 2002, Price &
Monaghan 2007) sums with the particle's own h instead, h_i tied to rho_i by
h_i = eta (m_i / rho_i)^(1/d) (parsph.physics.gradh solves for it), and gives

    Omega_i = 1 + h_i / (d rho_i) sum_j m_j dW(r_ij, h_i)/dh_i,

the velocity terms divided by Omega_i, and with kernel-softened gravity the
softening term zeta_i = (dh_i/drho_i) sum_j m_j dphi(r_ij, h_ij)/dh_ij (j != i,
as in the potential), stored as G zeta_i / (2 Omega_i), the
coefficient of the force's correction term.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from parsph.effects import Effect
from parsph.physics.density_terms import (corrected_gradient, kernel_terms, velocity_terms,
                                          zeta_sum)
from parsph.physics.neighbours import check_support, neighbour_lists
from parsph.tree.groups import ZERO

#: grad-h Omega's floor: it reaches 0 only where a particle's own term is all its
#: density (a lone particle, a set smaller than the neighbour number)
OMEGA_MIN = 0.05


#: the stand-in for an output a scene does not ask for: an empty array of the output's
#: rank, so that density_sum has one type signature and compiles once
NO_FIELD = np.zeros(0)
NO_GRADIENT = np.zeros((0, 3, 3))
NO_VELOCITY = np.zeros((0, 3))


# error_model numpy: the softening law's unused branch divides by zero at r = 0 (self term)
@njit(cache=True, error_model="numpy")
def density_sum(targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel, rho, divv, curlv,
                gradv, omega, zeta, soft, gscale, G):
    """rho[t] for particle targets[t], summed along its neighbour list (canonical order).

    The optional parts run for the arrays that are not empty (NO_VELOCITY, NO_FIELD,
    NO_GRADIENT). ``vel`` empty: density only. Otherwise divv, curlv get div v and
    |curl v|, and gradv (an (n, 3, 3) output) the corrected gradient d v_a / d x_b.
    ``omega`` empty: the pair-mean h_ij; an output: grad-h sums with h_i, and Omega_i.
    ``zeta`` (grad-h only): G zeta_i / (2 Omega_i) of the softening law ``soft`` with
    the gravitational h_ij = gscale (h_i + h_j) / 2."""
    _density_sum_range(ZERO, targets.size, targets, off, idx, pos, mass, h, period, dim, norm,
                       kernel, vel, rho, divv, curlv, gradv, omega, zeta, soft, gscale, G)


@njit(cache=True, parallel=True, error_model="numpy")
def density_sum_threaded(chunks, targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel,
                         rho, divv, curlv, gradv, omega, zeta, soft, gscale, G):
    """:func:`density_sum` over ``chunks`` runs of targets served by numba threads at
    once: each target sums its own list and writes only its own rows (the same bits)."""
    n = targets.size
    for c in prange(chunks):
        _density_sum_range(c * n // chunks, (c + 1) * n // chunks, targets, off, idx, pos, mass, h,
                           period, dim, norm, kernel, vel, rho, divv, curlv, gradv, omega, zeta,
                           soft, gscale, G)


@njit(cache=True, error_model="numpy")
def _density_sum_range(t0, t1, targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel,
                       rho, divv, curlv, gradv, omega, zeta, soft, gscale, G):
    """The loop of :func:`density_sum` over targets[t0:t1] (scratch arrays of its own)."""
    cap = 0
    for t in range(t0, t1):
        cap = max(cap, off[t + 1] - off[t])
    # the neighbours' x, y, z, h and m as unit-stride rows (separate arrays: rows of
    # one 2-d array defeat the vectoriser)
    nx, ny, nz, nh, nm = np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap)
    w = np.empty(cap)  # m_j W_ij
    gradh = omega.size > 0
    wh = np.empty(cap if gradh else 0)  # m_j dW/dh_i
    for t in range(t0, t1):
        i = targets[t]
        a, nk = off[t], off[t + 1] - off[t]
        for k in range(nk):
            j = idx[a + k]
            nx[k], ny[k], nz[k], nh[k], nm[k] = pos[j, 0], pos[j, 1], pos[j, 2], h[j], mass[j]
        s, dsh = kernel_terms(pos, i, h[i], nx, ny, nz, nh, nm, nk, period, dim, norm, kernel,
                              gradh, w, wh)
        rho[t] = s
        if gradh:
            omega[t] = max(1.0 + h[i] * dsh / (dim * s), OMEGA_MIN)
    if zeta.size > 0 or vel.size > 0:
        _optional_terms(t0, t1, targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel,
                        rho, divv, curlv, gradv, omega, zeta, soft, gscale, G)


@njit(cache=True, error_model="numpy")
def _optional_terms(t0, t1, targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel, rho,
                    divv, curlv, gradv, omega, zeta, soft, gscale, G):
    """The softening term and the velocity terms of the targets t0..t1-1, after their
    density: a function of its own, so that the density loop stays a tight loop."""
    gradh, with_zeta, with_vel = omega.size > 0, zeta.size > 0, vel.size > 0
    with_divv, with_curlv, with_gradv = divv.size > 0, curlv.size > 0, gradv.size > 0
    b = np.zeros((3, 3))
    m = np.zeros((3, 3))
    inv = np.zeros((3, 3))
    for t in range(t0, t1):
        i = targets[t]
        a, nk = off[t], off[t + 1] - off[t]
        s = rho[t]
        om = omega[t] if gradh else 1.0
        if with_zeta:
            zs = zeta_sum(a, a + nk, idx, i, pos, mass, h, period, kernel, soft, gscale)
            zeta[t] = 0.5 * G * h[i] * zs / (dim * s * om)
        if with_vel:
            dv, cx, cy, cz = velocity_terms(a, a + nk, idx, i, pos, vel, mass, h, period, dim,
                                            norm, kernel, gradh, with_gradv, b, m)
            if with_divv:
                divv[t] = dv / (s * om)
            if with_curlv:
                curlv[t] = math.sqrt(cx * cx + cy * cy + cz * cz) / (s * om)
            if with_gradv:
                corrected_gradient(b, m, dim, s, inv, gradv[t])


class SPHDensity(Effect):
    """Effect ``hydro.density``: neighbour lists and density (h comes from
    :class:`parsph.physics.smoothing.SmoothingLength`); with grad-h, Omega and the
    softening term as well."""

    name = "hydro.density"
    table = "hydro"
    reads = ("pos", "mass")
    neighbour_reads = ("pos", "mass", "h", "vel")

    def __init__(self, scene) -> None:
        from parsph.kernels import KERNEL_CODES, SUPPORT, kernel_norm

        self.scene = scene
        p = scene.hydro
        dim = scene.domain.dim
        if p is None:  # grad-h softening: the kernel's density of a gravity-only scene
            self.name, self.table = "gravity.density", "gravity"
        self.kernel = KERNEL_CODES[p.kernel if p is not None else "cubic"]
        self.norm = kernel_norm(self.kernel, dim)
        self.support = SUPPORT[self.kernel]
        self.gradh = scene.gradh
        #: grad-h pairs interact within the larger support: twice the pair-mean reach
        self.spread = 1.0 if self.gradh else 0.0
        self.soft = softening_term(scene) if self.gradh else None
        visc = scene.viscosity
        # block time steps drift rho and h of the inactive particles with div v
        self.divcurl = (visc is not None and visc.balsara) or scene.integrator.block_levels > 0
        self.gradient = visc is not None and visc.reconstruct
        extra = (("divv", "curlv") if self.divcurl else ()) + (("gradv",) if self.gradient else ())
        extra += (("omega",) if self.gradh else ()) + (("zeta",) if self.soft else ())
        self.fields = ("rho",) + extra
        self.writes = {"density": ("rho",) + extra}

    def prepare(self, ctx) -> None:
        ctx.kernel, ctx.norm, ctx.support = self.kernel, self.norm, self.support
        ctx.reach = 1.0 + self.spread
        # the lists below filter the k-th search's kept pairs when the rows stay the same
        # between the two: on one rank (several re-enter the work store in between)
        ctx.keep_pairs = not ctx.distributed

    def stages(self):
        return {"neighbours": self.neighbours, "density": self.density}

    def neighbours(self, ctx) -> None:
        h = ctx.store["h"]
        check_support(self.scene, ctx.period,
                      self.support * ctx.domain.max(float(h[ctx.own].max(initial=0.0))))
        ctx.nbr_off, ctx.nbr_idx = neighbour_lists(ctx, h, self.support, self.spread, ctx.active)
        ctx.pairs = ctx.nbr_idx.size
        # the load-balance weight of each own particle
        ctx.cost[ctx.rows] += np.diff(ctx.nbr_off)

    def density(self, ctx) -> None:
        s = ctx.store
        vel = ctx.vel if self.divcurl or self.gradient else NO_VELOCITY
        divv = ctx.out("divv") if self.divcurl else NO_FIELD
        curlv = ctx.out("curlv") if self.divcurl else NO_FIELD
        gradv = ctx.out("gradv") if self.gradient else NO_GRADIENT
        omega = ctx.out("omega") if self.gradh else NO_FIELD
        zeta = ctx.out("zeta") if self.soft else NO_FIELD
        soft, gscale, G = self.soft or (0, 1.0, 0.0)
        ctx.run_kernel(density_sum, density_sum_threaded, ctx.targets, ctx.nbr_off, ctx.nbr_idx,
                       s["pos"], s["mass"], s["h"], ctx.period, self.scene.domain.dim, self.norm,
                       self.kernel, vel, ctx.out("rho"), divv, curlv, gradv, omega, zeta, soft,
                       gscale, G)


def softening_term(scene) -> tuple[int, float, float] | None:
    """(softening law, gravitational h / hydro h, G) when grad-h needs the softening
    term: self-gravity softened by the kernel of the hydro h; else None."""
    from parsph.physics.gravity_laws import GAUSS_H, GAUSS_KERNEL, softening_code

    g = scene.gravity
    if not scene.gradh_softening:
        return None
    soft = softening_code(g.softening, scene.hydro.kernel if scene.hydro else "cubic")
    return soft, GAUSS_H if soft == GAUSS_KERNEL else 1.0, g.G
