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
from parsph.kernels import CUBIC, GAUSS_CUT, cubic_w_dwdh, kernel_dw, kernel_dwdh, kernel_w
from parsph.physics.gravity_laws import softened
from parsph.physics.neighbours import check_support, neighbour_lists
from parsph.tree.octree import min_image, pair_offset

#: grad-h Omega's floor: it reaches 0 only where a particle's own term is all its
#: density (a lone particle, a set smaller than the neighbour number)
OMEGA_MIN = 0.05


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


@njit(cache=True, inline="always", error_model="numpy")
def _kernel_terms(pos, i, h_i, nx, ny, nz, nh, nm, nk, period, dim, norm, kernel, gradh, w, wh):
    """w[k] = m_j W(r_ij, h) and (grad-h) wh[k] = m_j dW/dh(r_ij, h) for the neighbours
    at nx, ny, nz (their h and m in nh, nm), h = h_ij or (grad-h) h_i: the operations
    of the pair loop (the same bits) on unit-stride rows, one loop per case without
    branches, so that they run in vector lanes."""
    x0, x1, x2 = pos[i, 0], pos[i, 1], pos[i, 2]
    p0, p1, p2 = period[0], period[1], period[2]
    if kernel == CUBIC and not gradh:
        for k in range(nk):
            r = math.sqrt(_dist2(x0 - nx[k], x1 - ny[k], x2 - nz[k], p0, p1, p2))
            w[k] = nm[k] * cubic_w_dwdh(r, 0.5 * (h_i + nh[k]), dim, norm)[0]
    elif kernel == CUBIC:
        for k in range(nk):
            r = math.sqrt(_dist2(x0 - nx[k], x1 - ny[k], x2 - nz[k], p0, p1, p2))
            wk, whk = cubic_w_dwdh(r, h_i, dim, norm)
            w[k] = nm[k] * wk
            wh[k] = nm[k] * whk
    else:
        for k in range(nk):
            r = math.sqrt(_dist2(x0 - nx[k], x1 - ny[k], x2 - nz[k], p0, p1, p2))
            hk = h_i if gradh else 0.5 * (h_i + nh[k])
            w[k] = nm[k] * kernel_w(r, hk, dim, norm, kernel)
            if gradh:
                wh[k] = nm[k] * kernel_dwdh(r, hk, dim, norm, kernel)


@njit(cache=True, inline="always")
def _dist2(dx, dy, dz, p0, p1, p2) -> float:
    """The squared minimum-image length of (dx, dy, dz): pair_offset's operations."""
    dx = min_image(dx, p0)
    dy = min_image(dy, p1)
    dz = min_image(dz, p2)
    return dx * dx + dy * dy + dz * dz


# error_model numpy: the softening law's unused branch divides by zero at r = 0 (self term)
@njit(cache=True, error_model="numpy")
def density_sum(targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel, rho, divv, curlv,
                gradv, omega, zeta, soft, gscale, G):
    """rho[t] for particle targets[t], summed along its neighbour list (canonical order).

    ``vel`` None: density only (the velocity terms are compiled out). Otherwise
    divv, curlv (None or outputs) get div v and |curl v|, and gradv (None or an
    (n, 3, 3) output) the corrected gradient d v_a / d x_b. ``omega`` None: the
    pair-mean h_ij; an output: grad-h sums with h_i, and Omega_i. ``zeta`` (None or an
    output, grad-h only): G zeta_i / (2 Omega_i) of the softening law ``soft`` with the
    gravitational h_ij = gscale (h_i + h_j) / 2."""
    _density_sum_range(0, targets.size, targets, off, idx, pos, mass, h, period, dim, norm, kernel,
                       vel, rho, divv, curlv, gradv, omega, zeta, soft, gscale, G)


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
def _density_sum_range(t0, t1, targets, off, idx, pos, mass, h, period, dim, norm, kernel, vel, rho,
                       divv, curlv, gradv, omega, zeta, soft, gscale, G):
    """The loop of :func:`density_sum` over targets[t0:t1] (scratch arrays of its own)."""
    b = np.zeros((3, 3))
    m = np.zeros((3, 3))
    inv = np.zeros((3, 3))
    sreach = 2.0 if kernel == CUBIC else GAUSS_CUT  # the softening's reach in h_ij
    cap = 0
    for t in range(t0, t1):
        cap = max(cap, off[t + 1] - off[t])
    # the neighbours' x, y, z, h and m as unit-stride rows (separate arrays: rows of
    # one 2-d array defeat the vectoriser)
    nx, ny, nz, nh, nm = np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap)
    w = np.empty(cap)  # m_j W_ij
    wh = np.empty(cap if omega is not None else 0)  # m_j dW/dh_i
    for t in range(t0, t1):
        i = targets[t]
        a, nk = off[t], off[t + 1] - off[t]
        for k in range(nk):
            j = idx[a + k]
            nx[k], ny[k], nz[k], nh[k], nm[k] = pos[j, 0], pos[j, 1], pos[j, 2], h[j], mass[j]
        _kernel_terms(pos, i, h[i], nx, ny, nz, nh, nm, nk, period, dim, norm, kernel,
                      omega is not None, w, wh)
        s = 0.0
        dsh = 0.0  # grad-h: sum m_j dW/dh_i
        for k in range(nk):  # in list order: the canonical sums
            s += w[k]
        if omega is not None:
            for k in range(nk):
                dsh += wh[k]
        dv = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        zs = 0.0  # grad-h gravity: -sum m_j dphi/dh_ij
        if gradv is not None:
            b[:, :] = 0.0
            m[:, :] = 0.0
        for n in range(off[t], off[t + 1] if zeta is not None or vel is not None else 0):
            j = idx[n]
            dx, dy, dz = pair_offset(pos, i, j, period)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            hij = 0.5 * (h[i] + h[j])
            hk = hij if omega is None else h[i]
            # the potential has no self term, and beyond the softening dphi/dh = 0
            if zeta is not None and j != i and r < sreach * hij:
                # dphi/dh = -(phi + r dphi/dr) / h for any law phi = g(r/h) / h
                fr, ph = softened(r, gscale * hij, soft, 0.0)
                zs += mass[j] * (ph + r * r * fr) / hij
            if vel is not None:
                if r > 0.0:
                    g = mass[j] * kernel_dw(r, hk, dim, norm, kernel) / r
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
        om = 1.0
        if omega is not None:
            om = max(1.0 + h[i] * dsh / (dim * s), OMEGA_MIN)
            omega[t] = om
        if zeta is not None:
            zeta[t] = 0.5 * G * h[i] * zs / (dim * s * om)
        if divv is not None:
            divv[t] = dv / (s * om)
        if curlv is not None:
            curlv[t] = math.sqrt(cx * cx + cy * cy + cz * cz) / (s * om)
        if gradv is not None:
            _corrected_gradient(b, m, dim, s, inv, gradv[t])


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
        vel = ctx.vel if self.divcurl or self.gradient else None
        divv = ctx.out("divv") if self.divcurl else None
        curlv = ctx.out("curlv") if self.divcurl else None
        gradv = ctx.out("gradv") if self.gradient else None
        omega = ctx.out("omega") if self.gradh else None
        zeta = ctx.out("zeta") if self.soft else None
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
