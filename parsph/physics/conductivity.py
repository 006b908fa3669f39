"""Artificial conductivity (Price 2008): a diffusion of specific internal
energy across pressure jumps, a pair term of the fused force loop,

    (du/dt)_i += sum_j m_j alpha_u v_sig,ij (u_i - u_j) F_ij / rho_ij,
    v_sig,ij = sqrt(|P_i - P_j| / rho_ij),

with pair means rho_ij, h_ij and F_ij = dW/dr(r_ij, h_ij) <= 0, so that
heat flows from the hotter particle to the colder one and sum_i m_i du_i = 0
pair by pair (total energy is conserved). The signal speed vanishes where
the pressure is smooth (a contact discontinuity in pressure balance is
smoothed, a hydrostatic star is left alone), and it removes the excess
entropy that viscosity alone leaves at a strong convergent shock (the
"wall heating" of the Noh implosion).

As a term of the fused force loop (parsph.physics.pairloop) it reads u, P and
rho of i and of j (u and P travel to the ghosts), adds its own term to du/dt
after the energy update (it needs an energy equation) and sets no time step.
"""
from __future__ import annotations

from parsph.effects import Effect
from parsph.physics.pairloop import PairTerm


class ConductivityTerm(PairTerm):
    """alpha_u v_sig,ij (u_i - u_j) F_ij / rho_ij in du_i/dt."""

    mirrors = True
    shared = ("rho_ij", "vsig")  # symmetric in i and j
    name = "conductivity"
    order = 20
    reads = neighbour_reads = ("u", "P", "rho", "mass")
    accumulates = ("du",)

    def __init__(self, alpha_u: float) -> None:
        self.alpha_u = float(alpha_u)

    def params(self) -> tuple[str, ...]:
        return ("cond", "u", "P", "rho")

    def arguments(self, ctx) -> tuple:
        return (self.alpha_u, ctx.u, ctx.store["P"], ctx.store["rho"])

    def energy_statements(self) -> str:
        return """\
rho_ij = 0.5 * (rho[i] + rho[j])
vsig = math.sqrt(abs(P[i] - P[j]) / rho_ij)
dui += mass[j] * cond * vsig * (u[i] - u[j]) * gw * r / rho_ij
"""


class PriceConductivity(Effect):
    """Effect ``conductivity.price``: puts its term into the force loop, which then
    reads u and P of every neighbour (the ghosts get both)."""

    name = "conductivity.price"
    table = "conductivity"
    reads = ("u", "P", "rho", "h", "mass")
    neighbour_reads = ConductivityTerm.neighbour_reads
    fields = ()
    writes: dict = {}

    def __init__(self, scene) -> None:
        self.scene = scene
        self.p = scene.conductivity
        self.term = ConductivityTerm(self.p.alpha_u)

    def prepare(self, ctx) -> None:
        ctx.pair_terms[self.term.name] = self.term
