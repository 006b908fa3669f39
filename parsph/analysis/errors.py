"""Error measures against exact solutions and conservation laws, shared by the
validation tests and ``parsph study`` so that both report the same numbers.

Sedov shock radius: the SPH shock is smeared over a few h and, on a lattice,
not quite spherical, so the density peak lags the true shock by about h. We
use a moment that SPH and the similarity solution share instead: the
kinetic-energy-weighted mean radius, which is a fixed fraction f_KE of R_s
(0.9333 for gamma = 5/3 in 3D). R_s(SPH) = <r>_KE / f_KE.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from parsph.analysis.riemann import sod
from parsph.analysis.sedov import _profile, shock_radius


def sod_l1(x: np.ndarray, rho: np.ndarray, vx: np.ndarray, t: float, gamma: float = 1.4,
           half_width: float = 0.5) -> tuple[float, float]:
    """L1 errors of density and velocity against the exact Sod solution: the mean
    of |q_i - q_exact(x_i)| over the particles with |x| < half_width (the periodic
    tube's second, reflected pair of waves lies outside)."""
    rho_e, v_e, _ = sod(gamma).sample(x, t)
    inner = np.abs(x) < half_width
    return (float(np.mean(np.abs(rho - rho_e)[inner])),
            float(np.mean(np.abs(vx - v_e)[inner])))


def sedov_ke_fraction(gamma: float, nu: int) -> float:
    """<r>_KE / R_s of the similarity solution (nu = 2: cylindrical, 3: spherical)."""
    xi, V, G, _, _ = _profile(gamma, nu)
    w = G * (xi * V) ** 2 * xi ** (nu - 1)
    return float(np.trapezoid(w * xi, xi) / np.trapezoid(w, xi))


def sedov_radius(pos: np.ndarray, vel: np.ndarray, mass: np.ndarray, gamma: float,
                 nu: int = 3) -> float:
    """The SPH shock radius from the kinetic-energy-weighted mean radius of the
    first ``nu`` coordinates (the blast is centred at the origin)."""
    r = np.linalg.norm(pos[:, :nu], axis=1)
    kin = mass * np.einsum("ij,ij->i", vel, vel)
    return float(np.sum(kin * r) / np.sum(kin) / sedov_ke_fraction(gamma, nu))


def sedov_radius_error(pos: np.ndarray, vel: np.ndarray, mass: np.ndarray, t: float,
                       energy: float, rho0: float, gamma: float, nu: int = 3) -> float:
    """Signed relative error of the SPH shock radius against the Sedov-Taylor value."""
    exact = shock_radius(t, energy, rho0, gamma, nu)
    return sedov_radius(pos, vel, mass, gamma, nu) / exact - 1.0


def read_diagnostics(run_dir: str | Path) -> np.ndarray:
    """diagnostics.csv of a run folder as a structured array (one row per step)."""
    return np.genfromtxt(Path(run_dir) / "diagnostics.csv", delimiter=",", names=True)


def relative_drift(series: np.ndarray) -> float:
    """max |s / s_0 - 1| over a history (energy conservation, radius drift)."""
    series = np.asarray(series, dtype=float)
    return float(np.max(np.abs(series - series[0])) / abs(series[0]))


def lagrangian_radii(pos: np.ndarray, mass: np.ndarray, fractions=(0.1, 0.5, 0.9)) -> np.ndarray:
    """Radii about the centre of mass enclosing the given fractions of the
    particles (of the mass, for equal masses)."""
    com = (mass[:, None] * pos).sum(0) / mass.sum()
    r = np.sort(np.linalg.norm(pos - com, axis=1))
    return np.array([r[int(f * r.size)] for f in fractions])


def rms_relative_error(a: np.ndarray, a_ref: np.ndarray) -> float:
    """rms over particles of |a - a_ref| / |a_ref| (vectors, one row per particle)."""
    err = np.linalg.norm(a - a_ref, axis=1) / np.linalg.norm(a_ref, axis=1)
    return math.sqrt(float(np.mean(err**2)))


def force_error(sim, sample: int = 1000, seed: int = 1) -> float:
    """rms relative error of the gravitational accelerations of a random sample
    of particles against direct summation (collective: all ranks' particles)."""
    from parsph.physics.gravity import direct_gravity

    s, g, dom = sim.store, sim.scene.gravity, sim.domain
    effect = next(e for e in sim.effects if e.table == "gravity")
    hg = effect.grav_h(sim.ctx)
    pos, mass, hg, agrav = (dom.allgatherv(a) for a in (s["pos"], s["mass"], hg, s["agrav"]))
    n = mass.size
    idx = np.sort(np.random.default_rng(seed).choice(n, min(sample, n), replace=False))
    a = np.zeros((idx.size, 3))
    phi = np.zeros(idx.size)
    direct_gravity(pos, mass, hg, idx, effect.soft, g.epsilon, g.G, a, phi)
    return rms_relative_error(agrav[idx], a)


def lane_emden_profile_error(pos: np.ndarray, mass: np.ndarray, rho: np.ndarray, index: float,
                             M: float, R: float, G: float = 1.0, r_range=(0.1, 0.8),
                             shells: int = 10) -> np.ndarray:
    """Relative deviation of the SPH density from the Lane-Emden density, per
    shell: particles with r / R in ``r_range`` (about the centre of mass) are
    split into ``shells`` shells of equal particle number; for each, the mean
    SPH density over the mean Lane-Emden density at the particles' radii, minus 1.
    The surface (where the kernel reaches into vacuum) and the centre (a few h,
    softened) are left out by the default range."""
    from parsph.analysis.lane_emden import solve

    le = solve(index)
    alpha, rho_c, _ = le.scaled(M, R, G)
    centre = np.average(pos, axis=0, weights=mass)
    r = np.linalg.norm(pos - centre, axis=1)
    pick = np.flatnonzero((r >= r_range[0] * R) & (r <= r_range[1] * R))
    pick = pick[np.argsort(r[pick], kind="stable")]
    exact = rho_c * np.interp(r[pick] / alpha, le.xi, le.theta) ** index
    out = np.empty(shells)
    for k, part in enumerate(np.array_split(np.arange(pick.size), shells)):
        out[k] = rho[pick[part]].mean() / exact[part].mean() - 1.0
    return out
