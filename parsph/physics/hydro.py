"""Symmetric SPH pressure force and energy equation (thesis eqs. 2.20-2.23):

    dv_i/dt = - sum_j m_j (P_i/rho_i^2 + P_j/rho_j^2 + Pi_ij) grad_i W(r_ij, h_ij)
    du_i/dt =   sum_j m_j (P_i/rho_i^2 + Pi_ij / 2) v_ij . grad_i W(r_ij, h_ij)

One pair loop serves every combination of terms. Optional terms are passed as
``None`` or as values: numba compiles a separate specialisation for each
combination and prunes the branches of the ``None`` ones, so a scene without
viscosity, or without an energy equation, runs a loop that has no instructions
for them.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from parsph.effects import Effect
from parsph.kernels import kernel_dw
from parsph.physics.viscosity import mg_viscosity, reconstructed_vdotr
from parsph.tree.octree import pair_offset


@njit(cache=True)
def hydro_force(targets, off, idx, pos, vel, mass, h, rho, prho2, cs, period, dim, norm, kernel,
                visc, balsara, acc, du, mumax, cond, u, P, gradv, eta_crit):
    """Adds the accelerations of particle targets[t] to acc[t]; sets du[t], mumax[t].

    prho2 = P / rho^2 per particle. visc: None or (alpha, beta, eta2).
    balsara: None or the per-particle switch f_i. du: None (no energy
    equation) or the output array. mumax: None (no viscosity) or the array
    receiving max_j |mu_ij| for the viscous time-step criterion. cond: None
    (no conductivity) or alpha_u of the artificial conductivity
    (parsph.physics.conductivity), which reads u and P of both particles.
    gradv: None, or the velocity gradients (every row, ghosts too) with which mu_ij
    uses the limited midpoint reconstruction of v_ij (parsph.physics.viscosity)
    and its close-pair damping below r_ij / h_ij = eta_crit."""
    _hydro_force_range(0, targets.size, targets, off, idx, pos, vel, mass, h, rho, prho2, cs,
                       period, dim, norm, kernel, visc, balsara, acc, du, mumax, cond, u, P, gradv,
                       eta_crit)


@njit(cache=True, parallel=True)
def hydro_force_threaded(chunks, targets, off, idx, pos, vel, mass, h, rho, prho2, cs, period, dim,
                         norm, kernel, visc, balsara, acc, du, mumax, cond, u, P, gradv, eta_crit):
    """:func:`hydro_force` over ``chunks`` runs of targets served by numba threads at
    once: each target sums its own list and writes only its own rows (the same bits)."""
    n = targets.size
    for c in prange(chunks):
        _hydro_force_range(c * n // chunks, (c + 1) * n // chunks, targets, off, idx, pos, vel,
                           mass, h, rho, prho2, cs, period, dim, norm, kernel, visc, balsara, acc,
                           du, mumax, cond, u, P, gradv, eta_crit)


@njit(cache=True)
def _hydro_force_range(t0, t1, targets, off, idx, pos, vel, mass, h, rho, prho2, cs, period, dim,
                       norm, kernel, visc, balsara, acc, du, mumax, cond, u, P, gradv, eta_crit):
    """The loop of :func:`hydro_force` over targets[t0:t1]."""
    for t in range(t0, t1):
        i = targets[t]
        ax = 0.0
        ay = 0.0
        az = 0.0
        dui = 0.0
        mmax = 0.0
        for n in range(off[t], off[t + 1]):
            j = idx[n]
            if j == i:
                continue
            dx, dy, dz = pair_offset(pos, i, j, period)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 == 0.0:
                continue  # coincident particles: grad W vanishes by symmetry
            r = math.sqrt(r2)
            hij = 0.5 * (h[i] + h[j])
            gw = kernel_dw(r, hij, dim, norm, kernel) / r  # grad_i W = gw * (dx, dy, dz)
            vx = vel[i, 0] - vel[j, 0]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            vdotr = vx * dx + vy * dy + vz * dz
            pi_ij = 0.0
            if visc is not None:
                if vdotr < 0.0:
                    vr = vdotr
                    if gradv is not None:
                        vr = reconstructed_vdotr(gradv, i, j, dx, dy, dz, vdotr, r, hij, eta_crit)
                    if vr < 0.0:
                        mu = hij * vr / (r2 + visc[2] * hij * hij)
                        pi_ij = mg_viscosity(mu, 0.5 * (cs[i] + cs[j]), 0.5 * (rho[i] + rho[j]),
                                             visc[0], visc[1])
                        if balsara is not None:
                            pi_ij *= 0.5 * (balsara[i] + balsara[j])
                        mmax = max(mmax, -mu)
            f = mass[j] * (prho2[i] + prho2[j] + pi_ij) * gw
            ax -= f * dx
            ay -= f * dy
            az -= f * dz
            if du is not None:
                dui += mass[j] * (prho2[i] + 0.5 * pi_ij) * gw * vdotr
                if cond is not None:
                    rho_ij = 0.5 * (rho[i] + rho[j])
                    vsig = math.sqrt(abs(P[i] - P[j]) / rho_ij)
                    dui += mass[j] * cond * vsig * (u[i] - u[j]) * gw * r / rho_ij
        acc[t, 0] += ax
        acc[t, 1] += ay
        acc[t, 2] += az
        if du is not None:
            du[t] = dui
        if mumax is not None:
            mumax[t] = mmax


class PressureForce(Effect):
    """Effect ``hydro.pressure_force``: the fused pressure (+ viscosity) pair loop,
    and the Courant time-step criterion."""

    name = "hydro.pressure_force"
    table = "hydro"
    reads = ("pos", "vel", "mass", "h", "rho", "prho2", "cs")

    def __init__(self, scene) -> None:
        self.scene = scene
        self.energy = scene.energy_equation
        self.fields = ("acc",) + (("du",) if self.energy else ())
        self.writes = {"force": ("du",) if self.energy else ()}
        self.accumulates = ("acc",)

    def stages(self):
        return {"force": self.force}

    def force(self, ctx) -> None:
        s, own = ctx.store, ctx.own
        du = ctx.out("du") if self.energy else None
        mumax = ctx.out("mumax") if ctx.viscosity is not None else None
        ctx.run_kernel(hydro_force, hydro_force_threaded, ctx.targets, ctx.nbr_off, ctx.nbr_idx,
                       s["pos"], ctx.vel, s["mass"], s["h"], s["rho"], s["prho2"], s["cs"],
                       ctx.period, self.scene.domain.dim, ctx.norm, ctx.kernel, ctx.viscosity,
                       s[ctx.balsara] if ctx.balsara else None, ctx.out("acc"), du, mumax,
                       ctx.conductivity, ctx.u if ctx.conductivity is not None else None,
                       s["P"] if ctx.conductivity is not None else None,
                       s[ctx.reconstruct[0]] if ctx.reconstruct else None,
                       ctx.reconstruct[1] if ctx.reconstruct else 0.0)

    def timesteps(self, ctx) -> np.ndarray:
        """Courant: C h / (c + 1.2 (alpha c + beta max|mu|)) (Monaghan 1992)."""
        s, own = ctx.store, ctx.own
        c = s["cs"][own]
        signal = c
        if ctx.viscosity is not None:
            alpha, beta = ctx.viscosity[0], ctx.viscosity[1]
            signal = c + 1.2 * (alpha * c + beta * s["mumax"][own])
        with np.errstate(divide="ignore"):
            dt = np.where(signal > 0, s["h"][own] / signal, np.inf)
        return self.scene.integrator.courant * dt
