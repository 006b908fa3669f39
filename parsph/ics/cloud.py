"""A rotating, azimuthally perturbed gas cloud for protostellar collapse (after
Boss & Bodenheimer 1979).

A uniform sphere of mass M and radius R (density rho0 = 3 M / (4 pi R^3)) in
solid-body rotation about z, with the m = 2 density perturbation

    rho(R_cyl, phi, z) = rho0 (1 + A cos 2 phi)

made by moving equal-mass particles in azimuth only. The rotation is set by

    beta = E_rot / |E_grav|,   E_rot = (1/5) M R^2 Omega^2,   E_grav = -(3/5) G M^2 / R,
    so Omega = sqrt(3 beta G M / R^3),

the energies of the unperturbed uniform sphere. Moving particles in phi keeps
their distance from the axis, so the moment of inertia about z, and with it
E_rot, is that of the uniform sphere; E_grav changes only at order A^2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsph.errors import SceneError
from parsph.ics.gravitating import _require_gravity, ball, ball_requirements, stretch
from parsph.ics.share import MAX_PARTICLES, WHOLE, Share, chunk_mean, with_ids
from parsph.params import param


def omega_of_beta(beta: float, mass: float, radius: float, G: float) -> float:
    """Angular velocity of a uniform sphere with E_rot / |E_grav| = beta:
    Omega^2 = 3 beta G M / R^3."""
    return math.sqrt(3.0 * beta * G * mass / radius**3)


def perturb_azimuth(phi0: np.ndarray, amplitude: float, tol: float = 1e-15,
                    max_iter: int = 200) -> np.ndarray:
    """New azimuths phi of points uniform in phi0, such that their density becomes
    proportional to 1 + A cos 2 phi.

    The mass between 0 and phi must be the uniform mass between 0 and phi0:

        F(phi) = phi + (A / 2) sin 2 phi - phi0 = 0.

    F rises monotonically for 0 <= A < 1 (F' = 1 + A cos 2 phi > 0) and the root lies
    within A / 2 of phi0, so Newton steps safeguarded by bisection of that bracket
    find it for any such A (plain Newton overshoots where F' is small, A near 1)."""
    half = 0.5 * amplitude
    lo, hi = phi0 - half, phi0 + half
    phi = phi0.copy()
    # each azimuth stops at its own convergence, so that it does not depend on
    # which others are solved with it (a rank's share, or all particles)
    active = np.ones(phi.shape, bool)
    for _ in range(max_iter):
        f = phi + half * np.sin(2.0 * phi) - phi0
        lo = np.where(f < 0.0, phi, lo)
        hi = np.where(f > 0.0, phi, hi)
        new = phi - f / (1.0 + amplitude * np.cos(2.0 * phi))
        new = np.where((new > lo) & (new < hi), new, 0.5 * (lo + hi))
        converged = np.abs(new - phi) <= tol * math.pi
        phi = np.where(active, new, phi)
        active &= ~converged
        if not active.any():
            break
    return phi


class RotatingCloud:
    """Boss & Bodenheimer (1979) style cloud: a uniform sphere of mass M and radius R in
    solid-body rotation about z with Omega = sqrt(3 beta G M / R^3) (beta = E_rot / |E_grav|
    of the uniform sphere), and the m = 2 perturbation rho = rho0 (1 + A cos 2 phi) made by
    moving equal-mass particles in azimuth; centre of mass at rest at the origin."""

    kind = "rotating_cloud"

    @dataclass(frozen=True)
    class Params:
        n: int = param(8000, "number of particles", min=10, max=MAX_PARTICLES)
        mass: float = param(1.0, "total mass M", unit="mass", min=0.0, min_exclusive=True)
        radius: float = param(1.0, "radius R", unit="length", min=0.0, min_exclusive=True)
        beta: float = param(0.16, "rotational over gravitational binding energy, "
                            "E_rot / (-E_grav), of the uniform sphere; sets "
                            "Omega = sqrt(3 beta G M / R^3) about z",
                            min=0.0)
        amplitude: float = param(0.1, "amplitude A of the m = 2 perturbation rho0 (1 + A cos 2 "
                                 "phi), made by moving particles in phi", min=0.0, max=0.99)
        u0: float = param(0.0, "specific internal energy for an EOS with an energy equation "
                          "(ideal, h2_he; must then be > 0); unused by barotropic and "
                          "isothermal gas", unit="energy/mass", min=0.0)
        seed: int = param(1, "seed of the random lattice orientation (or glass)", min=0)
        base: str = param("lattice", "the uniform ball: a randomly rotated cubic lattice, or a "
                          "cut from a relaxed glass (no lattice axes)",
                          choices=("lattice", "glass"))

    @staticmethod
    def requirements(p: "RotatingCloud.Params", scene) -> list:
        return ball_requirements(p.base, p.n, p.seed)

    @staticmethod
    def generate(p: "RotatingCloud.Params", scene, share: Share = WHOLE) -> dict:
        _require_gravity(scene, RotatingCloud.kind)
        if scene.energy_equation and p.u0 <= 0.0:
            raise SceneError(f"initial.kind = '{RotatingCloud.kind}' with eos.kind = "
                             f"'{scene.eos.kind}' needs initial.u0 > 0 (the gas's specific "
                             "internal energy); or use eos.kind = 'barotropic' or 'isothermal'")
        if scene.domain.dim != 3:
            raise SceneError(f"initial.kind = '{RotatingCloud.kind}' is a 3D cloud: set "
                             "domain.dim = 3")
        lo, hi = share.rows(p.n)
        # both centrings are means over all particles, streamed the same on every rank
        centre = chunk_mean(lambda a, b: _sphere(p, a, b), p.n)
        pos = _perturbed(p, lo, hi, centre)
        if p.amplitude > 0.0:
            # the map commutes with phi -> phi + pi, so a ball symmetric under inversion
            # keeps its centre; the partly filled outer shell is not quite symmetric
            # (a shift of ~1e-4 R), so centre again
            pos[:, :2] -= chunk_mean(lambda a, b: _perturbed(p, a, b, centre)[:, :2], p.n)
        omega = omega_of_beta(p.beta, p.mass, p.radius, scene.gravity.G)
        vel = np.zeros_like(pos)
        vel[:, 0] = -omega * pos[:, 1]
        vel[:, 1] = omega * pos[:, 0]
        out = {"pos": pos, "vel": vel, "mass": np.full(hi - lo, p.mass / p.n)}
        if scene.energy_equation:
            out["u"] = np.full(hi - lo, p.u0)
        return with_ids(out, lo)


def _sphere(p: "RotatingCloud.Params", lo: int, hi: int) -> np.ndarray:
    """Rows lo..hi of the uniform sphere of radius R: the ball is sorted by radius, and
    stretching it so that the k-th point carries the enclosed mass fraction f = (k + 1/2)
    / n of a uniform sphere, r = R f^(1/3), puts the mass where a sphere of radius R has
    it (the ball alone is a few % smaller)."""
    return stretch(ball(p.base, p.n, p.seed, lo, hi), np.cbrt, p.n, lo) * p.radius


def _perturbed(p: "RotatingCloud.Params", lo: int, hi: int, centre: np.ndarray) -> np.ndarray:
    """Rows lo..hi of the centred sphere with the m = 2 perturbation of its azimuths."""
    pos = _sphere(p, lo, hi) - centre
    if p.amplitude > 0.0:
        r_cyl = np.hypot(pos[:, 0], pos[:, 1])
        phi = perturb_azimuth(np.arctan2(pos[:, 1], pos[:, 0]), p.amplitude)
        pos[:, 0] = r_cyl * np.cos(phi)
        pos[:, 1] = r_cyl * np.sin(phi)
    return pos
