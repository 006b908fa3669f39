"""The softened gravity's grad-h term (Price & Monaghan 2007): when the softening
length is the smoothing length and h follows the density, the potential energy

    E_pot = (G / 2) sum_i sum_{j != i} m_i m_j phi(r_ij, h_ij),   h_ij = (h_i + h_j) / 2,

changes with h as the particles move. Its gradient adds to the pull the tree
walk gives (which holds h fixed) the pair term

    a_i -= sum_j m_j [zeta'_i grad_i W(r_ij, h_i) + zeta'_j grad_i W(r_ij, h_j)],
    zeta'_i = G zeta_i / (2 Omega_i),  zeta_i = (dh_i/drho_i) sum_{j != i} m_j dphi(r_ij, h_ij)/dh_ij,

with zeta'_i from the density loop (parsph.physics.density), so that the total
energy is conserved without bookkeeping. The term runs in the fused pair loop
of the hydro force, or, in a gravity-only scene (``gravity.h_grav = "gradh"``),
in a loop of its own.
"""
from __future__ import annotations

from parsph.effects import Effect
from parsph.physics.pairloop import GRADH, PairTerm, fused_loop, ordered


class SofteningTerm(PairTerm):
    """The grad-h softening correction, added to acc."""

    mirrors = True
    name = "softening"
    order = 5
    reads = ("pos", "h", "zeta")
    neighbour_reads = ("pos", "mass", "h", "zeta")
    accumulates = ("acc",)

    def geometry(self) -> str:
        return GRADH

    def params(self) -> tuple[str, ...]:
        return ("zeta", "acc")

    def arguments(self, ctx) -> tuple:
        return (ctx.store["zeta"], ctx.out("acc"))

    def target_start(self) -> str:
        return "zx = 0.0\nzy = 0.0\nzz = 0.0"

    def pair(self) -> str:
        return ("fz = mass[j] * (zeta[i] * gwi + zeta[j] * gwj)\n"
                "zx -= fz * dx\nzy -= fz * dy\nzz -= fz * dz")

    def target_end(self) -> str:
        return "acc[t, 0] += zx\nacc[t, 1] += zy\nacc[t, 2] += zz"


class SofteningCorrection(Effect):
    """Effect ``gravity.gradh_softening``: puts :class:`SofteningTerm` in the fused
    pair loop; without hydro it runs that loop itself."""

    name = "gravity.gradh_softening"
    table = "gravity"
    reads = SofteningTerm.reads + ("mass",)
    neighbour_reads = SofteningTerm.neighbour_reads
    accumulates = ("acc",)

    def __init__(self, scene) -> None:
        self.scene = scene
        self.term = SofteningTerm()
        self.own_loop = scene.hydro is None

    def prepare(self, ctx) -> None:
        ctx.pair_terms[self.term.name] = self.term

    def stages(self):
        return {"force": self.force} if self.own_loop else {}

    def force(self, ctx) -> None:
        s = ctx.store
        terms = ordered(ctx.pair_terms.values())
        fused_loop(terms).run(ctx, (ctx.targets, ctx.nbr_off, ctx.nbr_idx, s["pos"], ctx.vel,
                                    s["mass"], s["h"], ctx.period, self.scene.domain.dim,
                                    ctx.norm, ctx.kernel), terms)
