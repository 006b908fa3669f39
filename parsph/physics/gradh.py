"""Grad-h smoothing lengths: h_i tied to the density, h_i = eta (m_i / rho_i)^(1/d).

rho_i = sum_j m_j W(r_ij, h_i) depends on h_i, so each particle solves

    f(h) = sum_j m_j W(r_ij, h) - m_i (eta / h)^d = 0,
    f'(h) = sum_j m_j dW(r_ij, h)/dh + d m_i (eta / h)^d / h   (= d rho Omega / h at the root)

by Newton-Raphson from the last step's h, inside a bracket that every step of
the iteration narrows (f < 0 below the root, where the particle's own term
dominates, and f > 0 above it), with bisection whenever a Newton step leaves
the bracket. Its candidates are the particles within a radius R_i = 1.1 x the
support of the starting h; an h whose support would pass R_i is not trusted,
and the particle is solved again with a larger radius.

eta follows from the neighbour number: the spline support 2 eta (m/rho)^(1/d)
holds N_N particles of a uniform set, N_N = V_d (2 eta)^d with V_d the volume
of the unit ball (2, pi, 4 pi / 3), and the Gaussian's h is scaled as the
thesis scales it (parsph.kernels.gaussian_h_factor).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from parsph.kernels import dw_shape, w_shape
from parsph.tree.groups import ZERO
from parsph.tree.octree import pair_offset

#: relative tolerance on h (gravity-only scenes; [hydro] h_tolerance otherwise)
TOLERANCE = 1e-6
#: the candidates' radius, in units of the starting h's support
GROW = 1.1
#: Newton-Raphson and bisection steps before a particle is given up on (never reached
#: in practice: Newton converges in 2-4 steps from the last step's h)
MAX_ITERATIONS = 100
#: rounds of larger candidate radii before the solver stops with a diagnosis
MAX_ROUNDS = 40
#: a candidate radius of this many key-cube sides holds the whole particle set
WHOLE_SET = 4.0


def check_eta(eta: float, dim: int, norm: float, n_neigh: int) -> None:
    """A root of f needs eta^d above the own term's weight W(0) h^d: else the
    particle's own kernel outweighs m (eta/h)^d at every h and h runs to 0."""
    from parsph.errors import SceneError

    if eta ** dim <= norm:
        raise SceneError(f"n_neigh = {n_neigh} is too few for grad-h smoothing lengths in "
                         f"{dim}D: a particle's own kernel weight alone exceeds its density "
                         f"relation; use at least {int(norm * (n_neigh / eta ** dim)) + 1}")


def eta_of(n_neigh: int, dim: int, h_factor: float) -> float:
    """eta with N_N = V_d (2 eta)^d neighbours in the spline support (x the
    Gaussian's h factor)."""
    ball = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}[dim]
    return h_factor * 0.5 * (n_neigh / ball) ** (1.0 / dim)


@njit(cache=True)
def solve_h(targets, off, idx, pos, mass, h0, reach, eta, dim, norm, kernel, support, tol,
            period, h, unsettled):
    """h[t] of particle targets[t] from h0[t], summing over its candidates (the list
    off/idx, complete within reach[t]). unsettled[t] is set where the root lies
    beyond reach[t] / support; h[t] is then a larger starting point."""
    most = 0
    for t in range(targets.size):
        most = max(most, off[t + 1] - off[t])
    rs = np.empty(most)  # the candidates within reach: distances and masses
    ms = np.empty(most)
    for t in range(targets.size):
        i = targets[t]
        nc = ZERO
        for n in range(off[t], off[t + 1]):
            j = idx[n]
            dx, dy, dz = pair_offset(pos, i, j, period)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            if r < reach[t]:  # the others add exact zeros at every h tried below
                rs[nc] = r
                ms[nc] = mass[j]
                nc += 1
        h[t], unsettled[t] = _newton(rs, ms, nc, mass[i], h0[t], reach[t] / support, eta, dim,
                                     norm, kernel, tol)


@njit(cache=True)
def _newton(rs, ms, nc, mi, h0, hcap, eta, dim, norm, kernel, tol):
    """(h, unsettled) of one particle: the root of f, or a larger start when the
    root lies beyond hcap (the candidates' limit)."""
    hh = min(h0, hcap)
    lo, up = 0.0, hcap
    bounded = False  # up is a point where f >= 0 (otherwise only the candidates' limit)
    for _ in range(MAX_ITERATIONS):
        hinv = 1.0 / hh
        hd = hinv if dim == 1 else (hinv * hinv if dim == 2 else hinv * hinv * hinv)
        sw = 0.0
        sh = 0.0
        for c in range(nc):
            q = rs[c] * hinv
            w = w_shape(q, kernel)
            sw += ms[c] * w
            sh += ms[c] * (dim * w + q * dw_shape(q, kernel))
        rho = norm * hd * sw
        drho = -norm * hd * hinv * sh  # d rho / dh
        q = eta * hinv
        rho_h = mi * (q if dim == 1 else (q * q if dim == 2 else q * q * q))
        f = rho - rho_h
        fp = drho + dim * rho_h * hinv
        if f < 0.0:
            lo = hh
        else:
            up, bounded = hh, True
        if not bounded and hh >= hcap:  # more neighbours are needed than were gathered
            return (max(hh - f / fp, 1.5 * hcap) if fp > 0.0 else 2.0 * hcap), True
        hn = hh - f / fp if fp > 0.0 else -1.0
        if not (lo < hn < up):
            hn = 0.5 * (lo + up) if bounded else min(2.0 * hh, hcap)
        if abs(hn - hh) <= tol * hh:
            return hn, False
        hh = hn
    return hh, False


def grad_h(ctx, h0: np.ndarray, eta: float, tol: float, dim: int) -> np.ndarray:
    """h of ``ctx.targets`` (own rows ``ctx.rows``) solved with their density, from
    h0 (one per target). On several ranks the ghosts within each candidate radius
    are imported first; the rounds end together on every rank."""
    from parsph.errors import RunError
    from parsph.physics.neighbours import neighbour_lists

    rows = np.arange(ctx.hi - ctx.lo) if ctx.active is None else ctx.active
    h = np.array(h0, dtype=np.float64)
    todo = np.arange(rows.size)
    reach = GROW * ctx.support * h
    for _ in range(MAX_ROUNDS):
        if ctx.distributed:
            radius = np.zeros(ctx.hi - ctx.lo)
            radius[rows[todo]] = reach[todo]
            ctx.enter_halo(radius, ("mass",))  # the ghosts' masses enter the density
        s = ctx.store
        hr = np.zeros(s.n)
        hr[ctx.lo + rows[todo]] = reach[todo] / ctx.support
        # spread 1 with ghosts at h = 0: every candidate within the target's own radius
        off, idx = neighbour_lists(ctx, hr, ctx.support, 1.0, rows[todo])
        out = np.empty(todo.size)
        unsettled = np.zeros(todo.size, np.bool_)
        solve_h(ctx.lo + rows[todo], off, idx, s["pos"], s["mass"], h[todo], reach[todo], eta,
                dim, ctx.norm, ctx.kernel, ctx.support, tol, ctx.period, out, unsettled)
        h[todo] = out
        # a kernel past the whole set (fewer particles than the relation needs: no
        # root) keeps the set's size as its h, as a lone particle does
        whole = unsettled & (reach[todo] > WHOLE_SET * ctx.length_scale)
        h[todo[whole]] = ctx.length_scale
        unsettled &= ~whole
        if not ctx.domain.any(bool(unsettled.any())):
            return h
        todo = todo[unsettled]
        reach[todo] = GROW * ctx.support * h[todo]
    raise RunError(f"grad-h smoothing lengths did not settle in {MAX_ROUNDS} rounds of larger "
                   "neighbour searches (too few particles for hydro.n_neigh?)")
