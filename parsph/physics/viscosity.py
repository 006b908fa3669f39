"""Monaghan & Gingold (1983) artificial viscosity, for approaching pairs only:

    mu_ij = h_ij v_ij . r_ij / (r_ij^2 + eta^2),   eta^2 = 0.01 h_ij^2
    Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij

with pair means c_ij and rho_ij. The optional Balsara (1995) switch scales
Pi_ij by (f_i + f_j) / 2, f = |div v| / (|div v| + |curl v| + 1e-4 c / h),
which removes most of the viscosity in shear flows.

The optional reconstruction (Frontiere, Raskin & Owen 2017; Rosswog 2015,
2020) replaces v_ij in mu_ij by the difference of the two velocities
linearly extrapolated to the pair midpoint with each particle's gradient
G = grad v (parsph.physics.density), limited by van Leer's limiter on the
projected slopes s_i = x_ij . G_i x_ij, s_j = x_ij . G_j x_ij:

    v_ij* . x_ij = v_ij . x_ij - phi_ij (s_i + s_j) / 2,
    phi_ij = 4 s_i s_j / (s_i + s_j)^2 (0 if s_i s_j <= 0),

so phi_ij (s_i + s_j) / 2 is the harmonic mean of the slopes. A linear
velocity field (any smooth compression, to first order) gets no viscosity;
at a shock one side's slope is small and the pair keeps its full v_ij.
phi_ij is damped by exp(-((eta - eta_c) / 0.2)^2) for pairs closer than
the mean spacing, eta = r_ij / h_ij < eta_c, which keeps particles from
passing through each other. The viscosity acts only if both v_ij . x_ij and
v_ij* . x_ij are negative, so its heating is never negative.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from parsph.effects import Effect


@njit(cache=True, inline="always")
def mg_viscosity(mu: float, c_ij: float, rho_ij: float, alpha: float, beta: float) -> float:
    return (-alpha * c_ij * mu + beta * mu * mu) / rho_ij


@njit(cache=True, inline="always")
def reconstructed_vdotr(gradv: np.ndarray, i: int, j: int, dx: float, dy: float, dz: float,
                        vdotr: float, r: float, hij: float, eta_crit: float) -> float:
    """v_ij* . x_ij of the limited midpoint reconstruction (see the module doc)."""
    si = 0.0
    sj = 0.0
    d = (dx, dy, dz)
    for a in range(3):
        for c in range(3):
            si += d[a] * gradv[i, a, c] * d[c]
            sj += d[a] * gradv[j, a, c] * d[c]
    if si * sj <= 0.0:
        return vdotr  # the slopes disagree: an extremum or a jump, no reconstruction
    phi = 4.0 * si * sj / ((si + sj) * (si + sj))
    eta = r / hij
    if eta < eta_crit:
        q = (eta - eta_crit) / 0.2
        phi *= math.exp(-q * q)
    return vdotr - 0.5 * phi * (si + sj)


@njit(cache=True)
def balsara_switch(divv, curlv, cs, h, out):
    for i in range(divv.size):
        a = abs(divv[i])
        out[i] = a / (a + curlv[i] + 1e-4 * cs[i] / h[i]) if a > 0.0 else 0.0


class MonaghanGingold(Effect):
    """Effect ``viscosity.monaghan_gingold``: the Pi_ij pair term of the force loop."""

    name = "viscosity.monaghan_gingold"
    table = "viscosity"
    reads = ("vel", "rho", "cs", "h", "balsara")

    def __init__(self, scene) -> None:
        self.scene = scene
        self.p = scene.viscosity
        self.fields = ("mumax",) + (("balsara",) if self.p.balsara else ())
        self.writes = {"switches": ("balsara",)} if self.p.balsara else {}
        if self.p.reconstruct:
            from parsph.kernels import KERNEL_CODES, SUPPORT

            # gradv comes from the density loop (parsph.physics.density)
            self.reads = MonaghanGingold.reads + ("gradv",)
            # the mean particle spacing in units of h: N_N neighbours fill the support
            d = scene.domain.dim
            ball = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}[d]
            support = SUPPORT[KERNEL_CODES[scene.hydro.kernel]]
            self.eta_crit = support * (ball / scene.n_neigh) ** (1.0 / d)

    def prepare(self, ctx) -> None:
        ctx.viscosity = (self.p.alpha, self.p.beta, self.p.eta2)
        ctx.balsara = "balsara" if self.p.balsara else None  # a field name: the store changes
        ctx.reconstruct = ("gradv", self.eta_crit) if self.p.reconstruct else None

    def stages(self):
        return {"switches": self.switch} if self.p.balsara else {}

    def switch(self, ctx) -> None:
        s, own = ctx.store, ctx.own
        balsara_switch(s["divv"][own], s["curlv"][own], s["cs"][own], s["h"][own],
                       s["balsara"][own])
