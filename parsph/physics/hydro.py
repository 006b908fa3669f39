"""Symmetric SPH pressure force and energy equation (thesis eqs. 2.20-2.23):

    dv_i/dt = - sum_j m_j (P_i/rho_i^2 + P_j/rho_j^2 + Pi_ij) grad_i W(r_ij, h_ij)
    du_i/dt =   sum_j m_j (P_i/rho_i^2 + Pi_ij / 2) v_ij . grad_i W(r_ij, h_ij)

The pressure term of the fused force pair loop (parsph.physics.pairloop) and the
effect that runs that loop. Other pair terms add into the two coefficients: Pi_ij
stands for the sum of their momentum parts (the viscosity's Pi_ij) and Pi_ij / 2
for the sum of their energy parts; terms of their own in du/dt (the
conductivity) follow the energy update. It reads pos, vel, h, P/rho^2 of i and
of j and m_j, adds into acc and sets du (with an energy equation). Courant step:
C h / (c + the terms' signal parts) (the viscosity's: 1.2 (alpha c + beta max|mu|)).

Grad-h SPH (``[hydro] formulation = "gradh"``; Springel & Hernquist 2002, Price &
Monaghan 2007) takes each side's own kernel and its Omega:

    dv_i/dt = - sum_j m_j [P_i / (Omega_i rho_i^2) grad_i W(r_ij, h_i)
                           + P_j / (Omega_j rho_j^2) grad_i W(r_ij, h_j) + Pi_ij grad_i W_ij]
    du_i/dt =   sum_j m_j [P_i / (Omega_i rho_i^2) grad_i W(r_ij, h_i) + Pi_ij / 2 grad_i W_ij]
                . v_ij

with grad_i W_ij the mean of the two gradients for the other terms (the
softened gravity's own grad-h term is parsph.physics.softening_terms).
"""
from __future__ import annotations

import numpy as np

from parsph.effects import Effect
from parsph.errors import SceneError
from parsph.physics.pairloop import GRADH, PairTerm, fused_loop, ordered


class PressureTerm(PairTerm):
    """The pressure force, and du/dt when the scene has an energy equation."""

    mirrors = True
    name = "pressure"
    order = 0
    reads = ("pos", "vel", "h", "prho2")
    neighbour_reads = ("pos", "vel", "mass", "h", "prho2")
    accumulates = ("acc",)

    def __init__(self, energy: bool, gradh: bool = False) -> None:
        self.energy_equation = energy
        self.gradh = gradh
        self.writes = ("du",) if energy else ()
        if gradh:
            self.reads = PressureTerm.reads + ("omega",)
            self.neighbour_reads = PressureTerm.neighbour_reads + ("omega",)

    def variant(self) -> tuple:
        return (self.energy_equation, self.gradh)

    def geometry(self) -> str:
        return GRADH if self.gradh else ""

    def params(self) -> tuple[str, ...]:
        return ("prho2", "acc") + (("du",) if self.energy_equation else ()) + \
            (("omega",) if self.gradh else ())

    def arguments(self, ctx) -> tuple:
        s = ctx.store
        out = (s["prho2"], ctx.out("acc")) + ((ctx.out("du"),) if self.energy_equation else ())
        return out + ((s["omega"],) if self.gradh else ())

    def target_start(self) -> str:
        code = "ax = 0.0\nay = 0.0\naz = 0.0" + ("\ndui = 0.0" if self.energy_equation else "")
        return code + ("\npoi = prho2[i] / omega[i]" if self.gradh else "")  # P_i/(Omega_i rho_i^2)

    def accumulate(self, momentum: str, energy: str, energy_statements: str) -> str:
        if self.gradh:
            mean = f" + ({momentum[3:]}) * gw" if momentum else ""  # the other terms' parts
            code = f"f = mass[j] * (poi * gwi + prho2[j] / omega[j] * gwj{mean})\n"
            work = f"(poi * gwi{f' + ({energy[3:]}) * gw' if energy else ''})"
        else:
            code = f"f = mass[j] * (prho2[i] + prho2[j]{momentum}) * gw\n"
            work = f"(prho2[i]{energy}) * gw"
        code += "ax -= f * dx\nay -= f * dy\naz -= f * dz\n"
        if self.energy_equation:
            code += f"dui += mass[j] * {work} * vdotr\n" + energy_statements
        elif energy_statements:
            raise SceneError("a pair term of this scene adds to du/dt, but the scene has no "
                             "energy equation")
        return code

    def target_end(self) -> str:
        return ("acc[t, 0] += ax\nacc[t, 1] += ay\nacc[t, 2] += az"
                + ("\ndu[t] = dui" if self.energy_equation else ""))


class PressureForce(Effect):
    """Effect ``hydro.pressure_force``: runs the fused pair loop of the scene's pair
    terms (``ctx.pair_terms``, its own pressure term first), and the Courant criterion."""

    name = "hydro.pressure_force"
    table = "hydro"

    def __init__(self, scene) -> None:
        self.scene = scene
        self.energy = scene.energy_equation
        self.term = PressureTerm(self.energy, scene.hydro.formulation == "gradh")
        self.neighbour_reads = self.term.neighbour_reads
        reads = ("pos", "vel", "mass", "h", "rho", "prho2", "cs")  # cs: the Courant step
        self.reads = tuple(dict.fromkeys(reads + self.term.reads + self.neighbour_reads))
        self.fields = ("acc",) + (("du",) if self.energy else ())
        self.writes = {"force": ("du",) if self.energy else ()}
        self.accumulates = ("acc",)

    def prepare(self, ctx) -> None:
        ctx.pair_terms[self.term.name] = self.term

    def stages(self):
        return {"force": self.force}

    def force(self, ctx) -> None:
        s = ctx.store
        terms = ordered(ctx.pair_terms.values())
        loop = fused_loop(terms)
        loop.run(ctx, (ctx.targets, ctx.nbr_off, ctx.nbr_idx, s["pos"], ctx.vel, s["mass"],
                       s["h"], ctx.period, self.scene.domain.dim, ctx.norm, ctx.kernel), terms)

    def timesteps(self, ctx) -> np.ndarray:
        """Courant: C h / (c + the pair terms' signal speeds) (Monaghan 1992)."""
        s, own = ctx.store, ctx.own
        c = s["cs"][own]
        signal = c
        for term in ordered(ctx.pair_terms.values()):
            extra = term.signal_speed(ctx, c)
            if extra is not None:
                signal = signal + extra
        with np.errstate(divide="ignore"):
            dt = np.where(signal > 0, s["h"][own] / signal, np.inf)
        return self.scene.integrator.courant * dt
