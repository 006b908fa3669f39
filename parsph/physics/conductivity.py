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
"""
from __future__ import annotations

from parsph.effects import Effect


class PriceConductivity(Effect):
    """Effect ``conductivity.price``: sets alpha_u for the force loop, which
    then reads u and P of every neighbour (the ghosts get both)."""

    name = "conductivity.price"
    table = "conductivity"
    reads = ("u", "P", "rho", "h")
    fields = ()
    writes: dict = {}

    def __init__(self, scene) -> None:
        self.scene = scene
        self.p = scene.conductivity

    def prepare(self, ctx) -> None:
        ctx.conductivity = float(self.p.alpha_u)
