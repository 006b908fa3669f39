"""A pair term from outside the package, as the recipe of docs/effects.md makes one:
a symmetric drag between neighbours that damps their relative radial velocity,

    Pi^drag_ij = -k h_ij v_ij . x_ij / (r_ij^2 + 0.01 h_ij^2)

added to the pair's momentum coefficient, and Pi^drag_ij / 2 to its energy
coefficient (the kinetic energy it removes becomes heat). It reads vel and h of
i and j, which every force evaluation has for its neighbours anyway."""
from __future__ import annotations

from dataclasses import dataclass

from parsph.effects import Effect
from parsph.params import param
from parsph.physics.pairloop import PairTerm


class DragTerm(PairTerm):
    name = "pair_drag"
    order = 50
    reads = neighbour_reads = ("vel", "h")

    def __init__(self, k: float) -> None:
        self.k = float(k)

    def params(self) -> tuple[str, ...]:
        return ("drag_k",)

    def arguments(self, ctx) -> tuple:
        return (self.k,)

    def pair(self) -> str:
        return "drag_ij = -drag_k * hij * vdotr / (r2 + 0.01 * hij * hij)"

    def momentum(self) -> str:
        return "drag_ij"

    def energy(self) -> str:
        return "0.5 * drag_ij"


class PairDrag(Effect):
    """Effect ``drag.pair``: puts its term into the force loop."""

    name = "drag.pair"
    table = "pair_drag"
    reads = neighbour_reads = DragTerm.neighbour_reads

    @dataclass(frozen=True)
    class Params:
        k: float = param(0.5, "drag coefficient", min=0.0)

    def __init__(self, scene) -> None:
        self.scene = scene
        self.term = DragTerm(scene.extra["pair_drag"].k)

    def prepare(self, ctx) -> None:
        ctx.pair_terms[self.term.name] = self.term
