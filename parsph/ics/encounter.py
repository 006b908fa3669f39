"""Two-body encounter: two relaxed stars on a chosen Kepler orbit.

Body 1 (the star) and body 2 (the protoplanet) are made and relaxed in
isolation (:func:`parsph.ics.gravitating.polytrope_body`: Lane-Emden
polytropes with an ideal gas, the hydrostatic models of the EOS with h2_he,
a barotrope or an isothermal gas, :mod:`parsph.ics.star_model`), then
placed as two point masses M = m_1 + m_2 would be on the relative orbit of
pericentre q and eccentricity e, at separation d_0 and approaching:

    r(f) = p / (1 + e cos f),  p = q (1 + e),
    v_r = sqrt(G M / p) e sin f,  v_t = sqrt(G M / p) (1 + e cos f),

with true anomaly f < 0 at r = d_0. The orbit lies in the x-y plane with
pericentre on +x and the angular momentum along +z; the centre of mass is at
the origin and at rest. Body 1's particles come first (IDs 0 .. n_1 - 1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsph.errors import SceneError
from parsph.ics.gravitating import Polytrope, _require_gravity, body_requirements, polytrope_body
from parsph.ics.share import MAX_PARTICLES, WHOLE, Share, chunk_mean, joined, segments, with_ids
from parsph.params import param


def orbit_state(q: float, e: float, d0: float, GM: float) -> tuple[np.ndarray, np.ndarray]:
    """Relative position and velocity (body 2 minus body 1) at separation d0,
    before pericentre."""
    p = q * (1.0 + e)
    cos_f = min(1.0, max(-1.0, (p / d0 - 1.0) / e))
    f = -math.acos(cos_f)
    r_hat = np.array([math.cos(f), math.sin(f), 0.0])
    t_hat = np.array([-math.sin(f), math.cos(f), 0.0])
    vk = math.sqrt(GM / p)
    return d0 * r_hat, vk * (e * math.sin(f) * r_hat + (1.0 + e * cos_f) * t_hat)


def time_to_pericentre(q: float, e: float, d0: float, GM: float) -> float:
    """Kepler time from separation d0 to pericentre q (elliptic, parabolic or
    hyperbolic relative orbit)."""
    if abs(e - 1.0) < 1e-12:  # Barker's equation, D = tan(f / 2)
        D = math.sqrt(d0 / q - 1.0)
        return math.sqrt(2.0 * q**3 / GM) * (D + D**3 / 3.0)
    a = q / abs(1.0 - e)
    mean_motion = math.sqrt(GM / a**3)
    if e < 1.0:
        E = math.acos(min(1.0, (1.0 - d0 / a) / e))
        return (E - e * math.sin(E)) / mean_motion
    H = math.acosh((1.0 + d0 / a) / e)
    return (e * math.sinh(H) - H) / mean_motion


class Encounter:
    """Two relaxed stars (a star and a protoplanet; polytropes with an ideal gas,
    the hydrostatic models of any other EOS) approaching on a Kepler orbit of
    chosen pericentre and eccentricity: the capture encounter."""

    kind = "encounter"

    @dataclass(frozen=True)
    class Params:
        n_1: int = param(4000, "particles of body 1 (the star)", min=10, max=MAX_PARTICLES)
        mass_1: float = param(1.0, "mass of body 1", unit="mass", min=0.0, min_exclusive=True)
        radius_1: float = param(1.0, "radius of body 1", unit="length", min=0.0,
                                min_exclusive=True)
        index_1: float = param(1.5, "polytropic index of body 1 (ideal and polytropic EOS)",
                              min=0.0, min_exclusive=True, max=4.9)
        n_2: int = param(1000, "particles of body 2 (the protoplanet)", min=10, max=MAX_PARTICLES)
        mass_2: float = param(0.001, "mass of body 2", unit="mass", min=0.0, min_exclusive=True)
        radius_2: float = param(0.1, "radius of body 2", unit="length", min=0.0,
                                min_exclusive=True)
        index_2: float = param(1.5, "polytropic index of body 2 (ideal and polytropic EOS)",
                              min=0.0, min_exclusive=True, max=4.9)
        pericentre: float = param(2.0, "pericentre distance q of the point-mass orbit",
                                  unit="length", min=0.0, min_exclusive=True)
        eccentricity: float = param(1.0, "eccentricity e (< 1 bound, 1 parabolic, > 1 "
                                    "hyperbolic)", min=0.0, min_exclusive=True)
        separation: float = param(8.0, "initial separation d_0 (> q, approaching)",
                                  unit="length", min=0.0, min_exclusive=True)
        base: str = param("glass", "the uniform ball each body is stretched from",
                          choices=("lattice", "glass"))
        relax: float = param(5.0, "damped relaxation of each body before t = 0, in its "
                             "dynamical times sqrt(R^3 / G M); 0: none", min=0.0)
        damping: float = param(0.3, "damping time of the relaxation, in dynamical times",
                               min=0.0, min_exclusive=True)
        seed: int = param(1, "seed of body 1's glass (body 2 uses seed + 1)", min=0)

    @staticmethod
    def requirements(p: "Encounter.Params", scene) -> list:
        _require_gravity(scene, "encounter")
        return [r for k in (1, 2) for r in body_requirements(_body(p, k), scene)]

    @staticmethod
    def generate(p: "Encounter.Params", scene, share: Share = WHOLE) -> dict:
        _require_gravity(scene, "encounter")
        _check_orbit(p)
        m1, m2 = p.mass_1, p.mass_2
        r_rel, v_rel = orbit_state(p.pericentre, p.eccentricity, p.separation,
                                   scene.gravity.G * (m1 + m2))
        lo, hi = share.rows(p.n_1 + p.n_2)
        parts = []
        for k, (a, b), frac in zip((1, 2), segments([p.n_1, p.n_2], lo, hi),
                                   (-m2 / (m1 + m2), m1 / (m1 + m2))):
            body = _body(p, k)
            part = polytrope_body(body, scene, a, b)
            part["pos"] = part["pos"] - _centre(body, scene) + frac * r_rel
            part["vel"] = part["vel"] + frac * v_rel
            parts.append(part)
        return with_ids(joined(parts), lo)


def _body(p: "Encounter.Params", k: int) -> Polytrope.Params:
    return Polytrope.Params(n=getattr(p, f"n_{k}"), index=getattr(p, f"index_{k}"),
                            mass=getattr(p, f"mass_{k}"), radius=getattr(p, f"radius_{k}"),
                            seed=p.seed + k - 1, base=p.base, relax=p.relax, damping=p.damping)


def _centre(body: Polytrope.Params, scene) -> np.ndarray:
    """Centre of mass of a body (equal masses: the mean position, streamed over
    all its particles)."""
    return chunk_mean(lambda a, b: polytrope_body(body, scene, a, b)["pos"], body.n)


def _check_orbit(p: "Encounter.Params") -> None:
    q, e, d0 = p.pericentre, p.eccentricity, p.separation
    if d0 <= q:
        raise SceneError(f"initial.separation = {d0:g} must exceed initial.pericentre = {q:g}")
    if e < 1.0 and d0 > q * (1.0 + e) / (1.0 - e):
        raise SceneError(f"initial.separation = {d0:g} lies beyond the apocentre "
                         f"{q * (1 + e) / (1 - e):g} of the bound orbit (q = {q:g}, e = {e:g})")
    if d0 < p.radius_1 + p.radius_2:
        raise SceneError(f"initial.separation = {d0:g} is smaller than radius_1 + radius_2 = "
                         f"{p.radius_1 + p.radius_2:g}: the bodies would start overlapping")
