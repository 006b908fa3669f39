"""Self-gravitating initial conditions: Evrard's collapse and a polytrope in
hydrostatic equilibrium (the Plummer sphere is :mod:`parsph.ics.plummer`).
Radial profiles are made by radial stretching of a uniform ball sorted by
radius (equal masses), never by unequal masses: a particle's index is its
radius rank, so its stretched radius needs no other particle.

A glass ball and a relaxed star are read from the store: each generator
declares them in ``requirements(params, scene)``, and :mod:`parsph.prepare`
makes the missing ones before the engine generates the particles."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsph.errors import SceneError
from parsph.ics.glass_ball import glass_ball, glass_ball_request
from parsph.ics.lattice import lattice_ball
from parsph.ics.relax import RelaxedStarRequest, relaxation_scene, relaxed_polytrope
from parsph.ics.share import MAX_PARTICLES, WHOLE, Share, with_ids
from parsph.ics.star_model import read_model, star_request
from parsph.params import param


def ball(base: str, n: int, seed: int, lo: int = 0, hi: int | None = None) -> np.ndarray:
    """Rows lo..hi of the uniform ball of n points sorted by radius (glass or lattice)."""
    return glass_ball(n, seed, lo, hi) if base == "glass" else lattice_ball(n, seed, lo, hi)


def ball_requirements(base: str, n: int, seed: int) -> list:
    """The stored inputs of :func:`ball`: its glass cube, or none for a lattice."""
    return [glass_ball_request(n, seed)] if base == "glass" else []


def stretch(pos: np.ndarray, radius_of_fraction, n: int | None = None, lo: int = 0) -> np.ndarray:
    """Move each point of rows lo.. of a ball of n points sorted by radius (default:
    the whole ball) along its direction, so that the k-th point, which carries the
    enclosed mass fraction f = (k + 1/2) / n, lands at radius_of_fraction(f): the
    row's index is its radius rank, so no row needs the others."""
    n = pos.shape[0] if n is None else n
    r = np.linalg.norm(pos, axis=1)
    f = (lo + np.arange(pos.shape[0]) + 0.5) / n
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(r > 0, radius_of_fraction(f) / r, 0.0)
    return pos * scale[:, None]


def _require_gravity(scene, kind: str) -> None:
    if scene.gravity is None:
        raise SceneError(f"initial.kind = '{kind}' needs a [gravity] table")


class Evrard:
    """Evrard (1988) collapse: a cold gas sphere, rho = M / (2 pi R^2 r),
    u = 0.05 G M / R, at rest."""

    kind = "evrard"

    @dataclass(frozen=True)
    class Params:
        n: int = param(10000, "number of particles", min=10, max=MAX_PARTICLES)
        mass: float = param(1.0, "total mass M", min=0.0, min_exclusive=True)
        radius: float = param(1.0, "radius R", min=0.0, min_exclusive=True)
        u0: float = param(0.05, "specific internal energy in units of G M / R", min=0.0,
                          min_exclusive=True)
        seed: int = param(1, "seed of the random lattice orientation (or glass)", min=0)
        base: str = param("lattice", "the uniform ball that is stretched: a randomly rotated "
                          "cubic lattice, or a cut from a relaxed glass (no lattice axes)",
                          choices=("lattice", "glass"))

    @staticmethod
    def requirements(p: "Evrard.Params", scene) -> list:
        return ball_requirements(p.base, p.n, p.seed)

    @staticmethod
    def generate(p: "Evrard.Params", scene, share: Share = WHOLE) -> dict:
        _require_gravity(scene, "evrard")
        lo, hi = share.rows(p.n)
        # M(<r) = M (r/R)^2
        pos = stretch(ball(p.base, p.n, p.seed, lo, hi), np.sqrt, p.n, lo) * p.radius
        out = {"pos": pos, "vel": np.zeros_like(pos), "mass": np.full(hi - lo, p.mass / p.n)}
        if scene.energy_equation:
            out["u"] = np.full(hi - lo, p.u0 * scene.gravity.G * p.mass / p.radius)
        return with_ids(out, lo)


class Polytrope:
    """A static star of mass M and radius R, made by stretching a lattice or glass
    ball (equal masses), optionally relaxed with damping before t = 0
    (:mod:`parsph.ics.relax`). With an ideal gas it is the polytrope of index n
    (Lane-Emden) and u makes P = K rho^(1 + 1/n) for any gamma (the star is
    hydrostatic; it is adiabatic throughout only for gamma = 1 + 1/n); with
    eos.kind = 'polytropic' the EOS itself must be that P(rho). With 'h2_he' it
    is the isentropic star of M and R (or M and a central temperature) solved
    with the EOS, u on its adiabat; with 'barotropic' or 'isothermal' the
    hydrostatic sphere of mass M within R (:mod:`parsph.ics.star_model`)."""

    kind = "polytrope"

    @dataclass(frozen=True)
    class Params:
        n: int = param(5000, "number of particles", min=10, max=MAX_PARTICLES)
        index: float = param(1.5, "polytropic index (ideal and polytropic EOS; the other EOS "
                              "set the structure themselves)", min=0.0, min_exclusive=True,
                              max=4.9)
        mass: float = param(1.0, "total mass M", unit="mass", min=0.0, min_exclusive=True)
        radius: float = param(1.0, "radius R", unit="length", min=0.0, min_exclusive=True)
        central_temperature: float = param(0.0, "h2_he: the central temperature of the "
                                           "isentropic star, whose radius then follows (and "
                                           "initial.radius is unused); 0: the star of radius "
                                           "R", unit="K", min=0.0)
        seed: int = param(1, "seed of the random lattice orientation (or glass)", min=0)
        base: str = param("lattice", "the uniform ball that is stretched: a randomly rotated "
                          "cubic lattice, or a cut from a relaxed glass (no lattice axes)",
                          choices=("lattice", "glass"))
        relax: float = param(0.0, "damped relaxation before t = 0, in dynamical times "
                             "sqrt(R^3 / G M); 0: start from the stretched ball", min=0.0)
        damping: float = param(0.3, "damping time of the relaxation, in dynamical times",
                               min=0.0, min_exclusive=True)
        breathe: float = param(0.0, "homologous radial velocity v = breathe (r / R) sqrt(G M / R) "
                               "given at t = 0 (after any relaxation): excites the fundamental "
                               "radial mode", min=-1.0, max=1.0)

    @staticmethod
    def requirements(p: "Polytrope.Params", scene) -> list:
        return body_requirements(p, scene)

    @staticmethod
    def generate(p: "Polytrope.Params", scene, share: Share = WHOLE) -> dict:
        _require_gravity(scene, "polytrope")
        lo, hi = share.rows(p.n)
        out = with_ids(polytrope_body(p, scene, lo, hi), lo)
        if p.breathe:
            radius = star_radius(p, scene)
            v_unit = math.sqrt(scene.gravity.G * p.mass / radius)
            out["vel"] = out["pos"] * (p.breathe * v_unit / radius)
        return out


#: the keys of Polytrope.Params that describe the star (not its relaxation)
BODY_KEYS = ("n", "index", "mass", "radius", "seed", "base")


def relaxation_request(p: "Polytrope.Params", scene, K: float | None = None,
                       radius: float | None = None) -> RelaxedStarRequest:
    """The stored star that the relaxation of this star (``p.relax > 0``) makes: a
    polytrope of constant K relaxes with P = K rho^(1 + 1/n), any other star with
    the scene's own EOS (radius: the star's, if it is not ``p.radius``)."""
    radius = p.radius if radius is None else radius
    t_dyn = math.sqrt(radius**3 / (scene.gravity.G * p.mass))
    body = {k: getattr(p, k) for k in BODY_KEYS}
    if K is not None:
        eos = {"kind": "polytropic", "K": K, "gamma": 1.0 + 1.0 / p.index}
    else:
        eos = dict(scene.source["eos"])
        if p.central_temperature > 0.0:
            body["central_temperature"] = p.central_temperature
    raw = relaxation_scene(scene.source, body, eos, p.relax * t_dyn)
    return RelaxedStarRequest.of(raw, p.damping * t_dyn)


def _star_request(p: "Polytrope.Params", scene):
    return star_request(scene, p.mass, p.radius, p.central_temperature)


def star_radius(p: "Polytrope.Params", scene) -> float:
    """The star's radius: R, or its model's at a central temperature."""
    req = _star_request(p, scene)
    return read_model(req).radius if req is not None and req.radius == 0.0 else p.radius


def body_requirements(p: "Polytrope.Params", scene) -> list:
    """The stored inputs of :func:`polytrope_body`: the relaxed star (whose own
    relaxation needs the ball's glass), or the glass of an unrelaxed glass ball;
    first the star's model where the EOS is not an ideal gas or a polytrope (a
    relaxation whose duration follows from the model's radius is named only once
    the model is stored)."""
    _require_gravity(scene, "polytrope")
    model = _star_request(p, scene)
    if model is not None:
        if p.relax <= 0:
            return [model] + ball_requirements(p.base, p.n, p.seed)
        if model.radius == 0.0 and not model.path.exists():
            return [model]
        return [model, relaxation_request(p, scene, radius=star_radius(p, scene))]
    if p.relax > 0:
        from parsph.analysis.lane_emden import solve

        K = solve(p.index).scaled(p.mass, p.radius, scene.gravity.G)[2]
        return [relaxation_request(p, scene, K)]
    return ball_requirements(p.base, p.n, p.seed)


def polytrope_body(p: "Polytrope.Params", scene, lo: int = 0, hi: int | None = None) -> dict:
    """pos, vel (at rest), mass and (with an energy equation) u of rows lo..hi
    (default: all) of one star centred on the origin, relaxed if ``p.relax > 0``:
    a Lane-Emden polytrope, or the star's stored model (:func:`model_body`)."""
    from parsph.analysis.lane_emden import solve

    hi = p.n if hi is None else hi
    if _star_request(p, scene) is not None:
        return model_body(p, scene, lo, hi)
    le = solve(p.index)
    alpha, rho_c, K = le.scaled(p.mass, p.radius, scene.gravity.G)
    _check_polytrope_eos(scene, K, p.index)
    if p.relax > 0:
        star = relaxed_polytrope(relaxation_request(p, scene, K), lo, hi)
        pos, rho = star["pos"], star["rho"]
    else:
        frac = le.mass_fraction(le.xi)
        pos = stretch(ball(p.base, p.n, p.seed, lo, hi),
                      lambda f: np.interp(f, frac, le.xi) * alpha, p.n, lo)
        theta = np.interp(np.linalg.norm(pos, axis=1) / alpha, le.xi, le.theta)
        rho = rho_c * np.maximum(theta, 1e-6) ** p.index
    out = {"pos": pos, "vel": np.zeros_like(pos), "mass": np.full(hi - lo, p.mass / p.n)}
    if scene.energy_equation:
        out["u"] = K * rho ** (1.0 / p.index) / (scene.eos.gamma - 1.0)
    return out


def model_body(p: "Polytrope.Params", scene, lo: int = 0, hi: int | None = None) -> dict:
    """A star from its hydrostatic model: the ball stretched to the model's M(<r)
    (or the relaxed star), u on the model's adiabat at the model's density at each
    particle's radius (or at the relaxed SPH density, as for a polytrope)."""
    model = read_model(_star_request(p, scene))
    if p.relax > 0:
        star = relaxed_polytrope(relaxation_request(p, scene, radius=star_radius(p, scene)),
                                 lo, hi)
        pos, rho = star["pos"], star["rho"]
    else:
        hi = p.n if hi is None else hi
        pos = stretch(ball(p.base, p.n, p.seed, lo, hi), model.radius_of_fraction, p.n, lo)
        rho = model.rho_at(np.linalg.norm(pos, axis=1))
    out = {"pos": pos, "vel": np.zeros_like(pos), "mass": np.full(pos.shape[0], p.mass / p.n)}
    if scene.energy_equation:
        out["u"] = model.u_of_rho(rho)
    return out


def _check_polytrope_eos(scene, K: float, index: float) -> None:
    kind = scene.eos.kind if scene.eos is not None else None
    if kind == "ideal":
        return
    if kind == "polytropic":
        gamma = 1.0 + 1.0 / index
        if abs(scene.eos.K - K) > 1e-9 * K or abs(scene.eos.gamma - gamma) > 1e-12:
            raise SceneError(f"initial.kind = 'polytrope' (index {index:g}) with eos.kind = "
                             f"'polytropic' needs eos.K = {K!r} and eos.gamma = {gamma!r} "
                             "(or use eos.kind = 'ideal')")
        return
    raise SceneError("a star (initial.kind = 'polytrope', 'encounter', 'embedded_polytrope') "
                     "needs an [eos]: 'ideal', 'polytropic' (with the star's K and gamma = "
                     "1 + 1/index), 'h2_he', 'barotropic' or 'isothermal'")
