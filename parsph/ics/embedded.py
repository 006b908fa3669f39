"""A dense polytrope embedded in a diffuse, hot medium: the extreme density
contrast case.

The star is one polytrope of mass M and radius R, built (and, with
``relax > 0``, relaxed in isolation) by
:func:`parsph.ics.gravitating.polytrope_body`. Around it a uniform medium of
density

    rho_medium = rho_star / contrast,   rho_star = 3 M / (4 pi R^3)

fills the shell r_gap < r < medium_radius R. The shell is cut out of a
stored glass cube (:func:`parsph.ics.glass.glass`), centred on the star and
scaled up so that the shell holds n_medium particles. Its inner radius r_gap
is R (or the radius of the outermost star particle, if larger) plus one
particle spacing of the star's surface layer (the median nearest-neighbour
distance of its outermost particles): no medium particle starts inside the
star or touching its particles.

Equal masses within each component: M / n for the star, rho_medium times the
shell volume over n_medium for the medium: the medium's particles are 3e-4
times as heavy as the star's at the defaults (2.5e-3 with 2,000 of them).
The star's particles come first (IDs 0 .. n - 1); everything starts at rest, the star
with the u of its (relaxed) hydrostatic profile, the medium with one uniform u (with an
energy equation; a barotropic or isothermal medium has the EOS's P(rho)). The star is a
Lane-Emden polytrope with an ideal gas, or the hydrostatic model of its EOS
(:mod:`parsph.ics.star_model`).

Defaults. u_medium = 0.75 G M / R: measured over 3 dynamical times with
2,000 + 2,000 particles, the density of the medium within 0.45 R of the gap
stays within 0.93 .. 1.25 of its start (0.76 .. 1.51 with the default
16,000), while at 0.25 the medium falls onto the star (up to 2.0x) and at
1.5 it drains away (down to 0.47x); the outer part of the shell, bounded by
vacuum, expands at any temperature, and the medium's pressure stays two to
three orders of magnitude below that of the star's outer 10% of mass.
n_medium = 16,000 gives the medium, around the default star of 2,000
particles, a nearest-neighbour spacing of about 0.18 R, close to the
0.12 .. 0.15 R of the star's outermost 20% of particles; its particles are
then about 3,000 times lighter than the star's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsph.errors import SceneError
from parsph.ics.glass import GlassRequest, glass
from parsph.ics.gravitating import Polytrope, _require_gravity, body_requirements, polytrope_body
from parsph.ics.share import MAX_PARTICLES, WHOLE, Share, sliced, with_ids
from parsph.params import param

#: fraction of the star's particles, outermost by radius, whose spacing sets the gap
SURFACE_FRACTION = 0.02
#: fewest particles of the medium's glass cube (a periodic glass needs its kernels
#: well inside the box)
GLASS_MIN = 1000


class EmbeddedPolytrope:
    """A relaxed polytrope (the star) at rest inside a uniform shell of hot,
    diffuse gas, contrast times less dense than the star's mean density and
    made of much lighter particles: the extreme density contrast hard case.
    The default u_medium = 0.75 G M / R (gamma = 5/3: P / rho = G M / (2 R),
    a pressure scale height of R / 2 at the star's surface) keeps the medium
    next to the star near its density for several dynamical times: a cooler
    medium falls onto the star, a hotter one drains away (measurements in
    :mod:`parsph.ics.embedded`). With another EOS than an ideal gas the star
    is its EOS's hydrostatic model (:mod:`parsph.ics.star_model`), and a medium
    without energy equation has the EOS's P(rho)."""

    kind = "embedded_polytrope"

    @dataclass(frozen=True)
    class Params:
        n: int = param(2000, "particles of the star", min=10, max=MAX_PARTICLES)
        index: float = param(1.5, "polytropic index of the star (ideal and polytropic EOS)",
                              min=0.0, min_exclusive=True, max=4.9)
        mass: float = param(1.0, "mass M of the star", unit="mass", min=0.0,
                            min_exclusive=True)
        radius: float = param(1.0, "radius R of the star", unit="length", min=0.0,
                              min_exclusive=True)
        base: str = param("glass", "the uniform ball the star is stretched from",
                          choices=("lattice", "glass"))
        relax: float = param(5.0, "damped relaxation of the star alone before t = 0, in "
                             "dynamical times sqrt(R^3 / G M); 0: none", min=0.0)
        damping: float = param(0.3, "damping time of the relaxation, in dynamical times",
                               min=0.0, min_exclusive=True)
        seed: int = param(1, "seed of the star's glass (the medium's glass uses seed + 1)",
                          min=0)
        contrast: float = param(1e4, "mean density of the star over the density of the medium",
                                min=1.0)
        medium_radius: float = param(3.0, "outer radius of the medium, in units of R", min=1.0,
                                     min_exclusive=True)
        n_medium: int = param(16000, "particles of the medium (the default gives it about the "
                              "particle spacing of the default star's outer layers)", min=50,
                              max=MAX_PARTICLES)
        u_medium: float = param(0.75, "specific internal energy of the medium, in units of "
                                "G M / R (the default keeps the medium next to the star "
                                "near its density for several dynamical times); unused by an "
                                "EOS without energy equation (barotropic, isothermal, "
                                "polytropic)", min=0.0, min_exclusive=True)

    @staticmethod
    def requirements(p: "EmbeddedPolytrope.Params", scene) -> list:
        # the shell's glass cube is sized by the gap, which needs the star itself
        # (read, or made from its own requirements): the medium's glass is asked
        # for only once the star is there, so prepare resolves it on a second pass
        _check_scene(scene)
        star = body_requirements(_star_params(p), scene)
        if any(not r.path.exists() for r in star):
            return star
        r_gap, r_out = _shell(p, scene)
        return star + [GlassRequest(shell_glass_size(p.n_medium, r_gap, r_out), seed=p.seed + 1)]

    @staticmethod
    def generate(p: "EmbeddedPolytrope.Params", scene, share: Share = WHOLE) -> dict:
        # the one generator made whole and then sliced: the medium's inner radius
        # is set by the spacing of the whole star's outermost particles, and the
        # shell is the glass points nearest that radius (a rank of the cube's radii)
        whole = _whole(p, scene)
        lo, hi = share.rows(p.n + p.n_medium)
        return with_ids(sliced(whole, lo, hi), lo)


def _whole(p: "EmbeddedPolytrope.Params", scene) -> dict:
    """All particles: the star's, then the medium's."""
    _check_scene(scene)
    star = polytrope_body(_star_params(p), scene)
    star["pos"] = star["pos"] - star["pos"].mean(axis=0)
    r_gap, r_out = _shell(p, scene, star["pos"])
    rho_medium = 3.0 * p.mass / (4.0 * math.pi * p.radius**3) / p.contrast
    volume = 4.0 * math.pi / 3.0 * (r_out**3 - r_gap**3)
    pos = shell_from_glass(p.n_medium, r_gap, r_out, p.seed + 1)
    medium = {"pos": pos, "vel": np.zeros_like(pos),
              "mass": np.full(p.n_medium, rho_medium * volume / p.n_medium)}
    if scene.energy_equation:  # without one the medium's pressure is the EOS's P(rho)
        medium["u"] = np.full(p.n_medium, p.u_medium * scene.gravity.G * p.mass / p.radius)
    return {k: np.concatenate([star[k], medium[k]]) for k in star}


def _check_scene(scene) -> None:
    _require_gravity(scene, EmbeddedPolytrope.kind)
    if scene.eos is None:
        raise SceneError(f"initial.kind = '{EmbeddedPolytrope.kind}' needs [hydro] and an "
                         "[eos]")


def _star_params(p: "EmbeddedPolytrope.Params") -> Polytrope.Params:
    return Polytrope.Params(n=p.n, index=p.index, mass=p.mass, radius=p.radius, seed=p.seed,
                            base=p.base, relax=p.relax, damping=p.damping)


def _shell(p: "EmbeddedPolytrope.Params", scene, star_pos: np.ndarray | None = None
           ) -> tuple[float, float]:
    """Inner and outer radius of the medium around the (centred) star."""
    if star_pos is None:
        star_pos = polytrope_body(_star_params(p), scene)["pos"]
        star_pos = star_pos - star_pos.mean(axis=0)
    r_gap = inner_radius(star_pos, p.radius)
    r_out = p.medium_radius * p.radius
    if r_gap >= r_out:
        raise SceneError(f"initial.medium_radius = {p.medium_radius:g} leaves no room for "
                         f"the medium: the star with its gap reaches {r_gap / p.radius:.3g} R")
    return r_gap, r_out


def inner_radius(star_pos: np.ndarray, radius: float) -> float:
    """Inner radius of the medium: the star's radius R (or its outermost
    particle, if that lies further out) plus one surface spacing, the median
    nearest-neighbour distance of the outermost SURFACE_FRACTION of the star's
    particles."""
    r = np.linalg.norm(star_pos, axis=1)
    order = np.argsort(r, kind="stable")
    k = min(r.size - 1, max(10, int(math.ceil(SURFACE_FRACTION * r.size))))
    nearest = np.empty(k)
    for i, j in enumerate(order[-k:]):
        d2 = np.sum((star_pos - star_pos[j]) ** 2, axis=1)
        d2[j] = np.inf  # not the particle itself
        nearest[i] = d2.min()
    return float(max(radius, r[order[-1]]) + np.median(np.sqrt(nearest)))


def shell_glass_size(n: int, r_in: float, r_out: float) -> int:
    """Particles of the glass cube a shell of n points is cut from."""
    volume = 4.0 * math.pi / 3.0 * (r_out**3 - r_in**3)
    return max(GLASS_MIN, int(math.ceil(1.1 * n * (2.0 * r_out) ** 3 / volume)))


def shell_from_glass(n: int, r_in: float, r_out: float, seed: int) -> np.ndarray:
    """n points of a stored glass in the shell r_in <= r < about r_out: a glass
    cube with 10% more particles than the cube of side 2 r_out needs at the
    shell's number density (at least GLASS_MIN), centred on the origin and scaled up; of its points
    beyond r_in, the n closest to the centre (the last lands near r_out)."""
    volume = 4.0 * math.pi / 3.0 * (r_out**3 - r_in**3)
    n_cube = shell_glass_size(n, r_in, r_out)
    side = (n_cube * volume / n) ** (1.0 / 3.0)
    pos = (glass(n_cube, seed=seed) - 0.5) * side
    r = np.linalg.norm(pos, axis=1)
    keep = np.flatnonzero(r >= r_in)
    keep = keep[np.argsort(r[keep], kind="stable")][:n]
    if keep.size < n:  # not seen: the cube holds ~10% more
        raise SceneError(f"the medium's glass cube holds only {keep.size} of the "
                         f"{n} particles beyond r = {r_in:.4g}")
    return pos[keep]
