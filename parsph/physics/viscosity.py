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

As a term of the fused force loop (parsph.physics.pairloop) it reads vel, h, cs,
rho (and balsara, gradv when on) of i and of j, adds Pi_ij to the pair's momentum
coefficient and Pi_ij / 2 to its energy coefficient, and writes mumax_i =
max_j |mu_ij| over the approaching pairs, whose part of the Courant signal speed
is 1.2 (alpha c_i + beta mumax_i).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from parsph.effects import Effect
from parsph.physics.pairloop import PairTerm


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


class ViscosityTerm(PairTerm):
    """Pi_ij of the force loop, with the Balsara switch and the reconstruction
    (variants of the code) when on."""

    mirrors = True
    name = "viscosity"
    order = 10
    imports = ("from parsph.physics.viscosity import mg_viscosity, reconstructed_vdotr",)
    writes = ("mumax",)

    def __init__(self, alpha: float, beta: float, eta2: float, balsara: bool,
                 eta_crit: float | None) -> None:
        self.alpha, self.beta, self.eta2 = float(alpha), float(beta), float(eta2)
        self.balsara = balsara
        self.eta_crit = eta_crit  # None: no reconstruction
        # mu and Pi_ij are symmetric in i and j (the pair means, v_ij . x_ij, h_ij)
        self.shared = ("mu", "pi_v", "approaching", "pi_ij") if eta_crit is None else ()
        extra = (("balsara",) if balsara else ()) + (("gradv",) if eta_crit is not None else ())
        self.reads = self.neighbour_reads = ("vel", "h", "cs", "rho") + extra

    def variant(self) -> tuple:
        return (self.balsara, self.eta_crit is not None)

    def params(self) -> tuple[str, ...]:
        return (("cs", "rho", "visc_alpha", "visc_beta", "visc_eta2")
                + (("balsara",) if self.balsara else ())
                + (("gradv", "eta_crit") if self.eta_crit is not None else ()) + ("mumax",))

    def arguments(self, ctx) -> tuple:
        s = ctx.store
        return ((s["cs"], s["rho"], self.alpha, self.beta, self.eta2)
                + ((s["balsara"],) if self.balsara else ())
                + ((s["gradv"], self.eta_crit) if self.eta_crit is not None else ())
                + (ctx.out("mumax"),))

    def target_start(self) -> str:
        return "mmax = 0.0"

    def pair(self) -> str:
        if self.eta_crit is None:
            # computed for every pair and selected for the approaching ones: a branch on
            # the sign of v_ij . x_ij is mispredicted for a large share of the pairs, and
            # costs more than the division it saves (the same bits either way)
            balsara = "\npi_v *= 0.5 * (balsara[i] + balsara[j])" if self.balsara else ""
            return f"""\
mu = hij * vdotr / (r2 + visc_eta2 * hij * hij)
pi_v = mg_viscosity(mu, 0.5 * (cs[i] + cs[j]), 0.5 * (rho[i] + rho[j]), visc_alpha,
                    visc_beta){balsara}
approaching = vdotr < 0.0
pi_ij = pi_v if approaching else 0.0
mmax = max(mmax, -mu if approaching else 0.0)
"""
        balsara = "\n        pi_ij *= 0.5 * (balsara[i] + balsara[j])" if self.balsara else ""
        return f"""\
pi_ij = 0.0
if vdotr < 0.0:
    vr = reconstructed_vdotr(gradv, i, j, dx, dy, dz, vdotr, r, hij, eta_crit)
    if vr < 0.0:
        mu = hij * vr / (r2 + visc_eta2 * hij * hij)
        pi_ij = mg_viscosity(mu, 0.5 * (cs[i] + cs[j]), 0.5 * (rho[i] + rho[j]),
                             visc_alpha, visc_beta){balsara}
        mmax = max(mmax, -mu)
"""

    def momentum(self) -> str:
        return "pi_ij"

    def energy(self) -> str:
        return "0.5 * pi_ij"

    def target_end(self) -> str:
        return "mumax[t] = mmax"

    def signal_speed(self, ctx, c):
        return 1.2 * (self.alpha * c + self.beta * ctx.store["mumax"][ctx.own])


class MonaghanGingold(Effect):
    """Effect ``viscosity.monaghan_gingold``: the Pi_ij pair term of the force loop."""

    name = "viscosity.monaghan_gingold"
    table = "viscosity"
    reads = ("vel", "rho", "cs", "h", "balsara")
    eta_crit = None

    def __init__(self, scene) -> None:
        self.scene = scene
        self.p = scene.viscosity
        self.fields = ("mumax",) + (("balsara",) if self.p.balsara else ())
        self.writes = {"switches": ("balsara",)} if self.p.balsara else {}
        if self.p.reconstruct:
            from parsph.kernels import KERNEL_CODES, SUPPORT

            # the mean particle spacing in units of h: N_N neighbours fill the support
            d = scene.domain.dim
            ball = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}[d]
            support = SUPPORT[KERNEL_CODES[scene.hydro.kernel]]
            self.eta_crit = support * (ball / scene.n_neigh) ** (1.0 / d)
        self.term = ViscosityTerm(self.p.alpha, self.p.beta, self.p.eta2, self.p.balsara,
                                  self.eta_crit)
        self.neighbour_reads = self.term.neighbour_reads
        # gradv (the reconstruction) comes from the density loop (parsph.physics.density)
        self.reads = tuple(dict.fromkeys(MonaghanGingold.reads + self.neighbour_reads))

    def prepare(self, ctx) -> None:
        ctx.pair_terms[self.term.name] = self.term

    def stages(self):
        return {"switches": self.switch} if self.p.balsara else {}

    def switch(self, ctx) -> None:
        """f for every own row, also the inactive ones under block steps (like the
        EOS stage): an inactive neighbour is seen at its predicted state, with its
        fresh cs and drifted h and the div v, curl v of its last evaluation; f enters
        only as the pair mean (f_i + f_j) / 2 of active pairs."""
        s, own = ctx.store, ctx.own
        balsara_switch(s["divv"][own], s["curlv"][own], s["cs"][own], s["h"][own],
                       s["balsara"][own])
