"""Equations of state: pressure and sound speed from density (and u).

ideal:       P = (gamma - 1) rho u,           c = sqrt(gamma P / rho)
isothermal:  P = c_s^2 rho,                   c = c_s
polytropic:  P = K rho^gamma,                 c = sqrt(gamma P / rho)
barotropic:  P = K_k rho^gamma_k on rho_k < rho <= rho_{k+1} (gamma 1, 7/5, 1.1, 5/3),
             continuous, c = sqrt(gamma_k P / rho)
h2_he:       P = rho k T / (mu m_H), T and mu from tables in u (and rho once the
             gas ionises), c = sqrt(Gamma_1 P / rho) (parsph.physics.h2_he)
isothermal, polytropic and barotropic have no u field and no energy equation.
"""
from __future__ import annotations

import numpy as np

from parsph.effects import Effect
from parsph.errors import RankError
from parsph.physics.h2_he import h2_he_table, pressure_h2_he
from parsph.units import Units

#: densities from which rho^2 overflows (the largest float is 1.8e308)
RHO_LIMIT = 1e154
#: adiabatic exponents of the barotropic pieces (Bate 1998 style): isothermal,
#: molecular and opaque, dissociating, atomic
BAROTROPIC_GAMMAS = (1.0, 7.0 / 5.0, 1.1, 5.0 / 3.0)


def pressure_ideal(rho: np.ndarray, u: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    p = (gamma - 1.0) * rho * u
    return p, np.sqrt(gamma * np.maximum(p, 0.0) / rho)


def pressure_isothermal(rho: np.ndarray, cs: float) -> tuple[np.ndarray, np.ndarray]:
    return cs * cs * rho, np.full(rho.size, cs)


def pressure_polytropic(rho: np.ndarray, K: float, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    p = K * rho**gamma
    return p, np.sqrt(gamma * p / rho)


def barotropic_anchors(cs: float, thresholds: tuple[float, float, float]
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Start density and pressure of every piece. Piece k is P = P_k (rho / rho_k)^gamma_k,
    i.e. K_k = P_k / rho_k^gamma_k, and P_{k+1} is piece k at rho_{k+1}: continuous by
    construction, and exactly so at the thresholds, where the ratio is 1."""
    rho_k = np.array((thresholds[0],) + tuple(thresholds))
    p_k = np.empty(4)
    p_k[0] = p_k[1] = cs * cs * thresholds[0]
    for k in (2, 3):
        p_k[k] = p_k[k - 1] * (rho_k[k] / rho_k[k - 1]) ** BAROTROPIC_GAMMAS[k - 1]
    return rho_k, p_k


def pressure_barotropic(rho: np.ndarray, cs: float, thresholds: tuple[float, float, float]
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Piecewise polytrope; a density equal to a threshold belongs to the lower piece."""
    rho_k, p_k = barotropic_anchors(cs, thresholds)
    k = np.searchsorted(np.asarray(thresholds), rho, side="left")
    g = np.asarray(BAROTROPIC_GAMMAS)[k]
    # the isothermal piece is written as c0^2 rho so that P / rho = c0^2 to rounding
    p = np.where(k == 0, cs * cs * rho, p_k[k] * (rho / rho_k[k]) ** g)
    return p, np.sqrt(g * p / rho)


class EquationOfState(Effect):
    """Effect ``eos.<kind>``: pressure, sound speed and P/rho^2 from rho (and u)."""

    table = "eos"
    reads = ("rho",)

    def __init__(self, scene) -> None:
        self.scene = scene
        self.p = scene.eos
        self.name = f"eos.{self.p.kind}"
        self.fields = ("P", "cs", "prho2") + (("u", "du") if scene.energy_equation else ())
        if scene.energy_equation:
            self.reads = ("rho", "u")
        self.writes = {"eos": ("P", "cs", "prho2")}
        if self.p.kind == "h2_he":
            units = Units.from_scene(scene.units)
            self.lookup = h2_he_table(self.p.X, self.p.Y, self.p.T_diss)
            self.u_to_cgs = units.energy_per_mass_cgs
            self.rho_to_cgs = units.mass_g / units.length_cm**3

    def stages(self):
        return {"eos": self.pressure}

    def pressure(self, ctx) -> None:
        """P, cs and P/rho^2 of every own row, the inactive ones of a block step
        included (not only ``ctx.out``'s rows): an inactive particle serves as a
        neighbour at its predicted state, rho drifted by the continuity equation
        and u predicted to the force time, and its pressure must be the one of
        that state (P/rho^2 from an old P and a drifted rho would be neither).
        Nothing reads an inactive row's previous P or cs: its time-step criteria
        count only at its own boundaries, where it is active and evaluated anew."""
        s, own, p = ctx.store, ctx.own, self.p
        rho = s["rho"][own]
        if p.kind == "ideal":
            P, c = pressure_ideal(rho, ctx.u[own], p.gamma)
        elif p.kind == "isothermal":
            P, c = pressure_isothermal(rho, p.cs)
        elif p.kind == "barotropic":
            P, c = pressure_barotropic(rho, p.cs, (p.rho_1, p.rho_2, p.rho_3))
        elif p.kind == "h2_he":
            P, c = pressure_h2_he(rho, ctx.u[own], self.lookup, u_to_cgs=self.u_to_cgs,
                                  rho_to_cgs=self.rho_to_cgs, ids=s["id"][own])
        else:
            P, c = pressure_polytropic(rho, p.K, p.gamma)
        s["P"][own] = P
        s["cs"][own] = c
        big = float(rho.max(initial=0.0))
        if RHO_LIMIT <= big < np.inf:  # P/rho^2 would be 0 and the pressure force gone
            raise RankError(f"a density of {big:.3g} in the scene's units: rho^2 in P/rho^2 "
                            "leaves the float range; choose [units] that bring it nearer 1")
        s["prho2"][own] = P / (rho * rho)

    def energies(self, ctx) -> dict:
        s, own, p = ctx.store, ctx.own, self.p
        m = s["mass"][own]
        if p.kind in ("ideal", "h2_he"):  # h2_he: u holds the dissociation and ionisation energy
            return {"thermal": float(np.sum(m * s["u"][own]))}
        if p.kind == "polytropic" and p.gamma > 1.0:
            return {"thermal": float(np.sum(m * s["P"][own] / ((p.gamma - 1.0) * s["rho"][own])))}
        # isothermal and barotropic: no thermal energy, since the integral of P / rho^2 over
        # the isothermal piece diverges logarithmically (the energy is radiated away)
        return {}
