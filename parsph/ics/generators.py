"""The generators of the first scene catalogue: shock tubes, Sedov blast,
colliding streams, a perturbed lattice and a random sphere."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsph.errors import SceneError
from parsph.kernels import CUBIC, kernel_norm, kernel_w_array
from parsph.params import param


def internal_energy(scene, p: np.ndarray | float, rho: np.ndarray | float):
    """u = P / ((gamma - 1) rho) for an ideal gas."""
    return np.asarray(p / ((scene.eos.gamma - 1.0) * rho), dtype=float)


#: the largest lattice a generator builds (~100 GB of particle data beyond it)
MAX_LATTICE = 10**9


def lattice(n_per_axis: tuple[int, int, int], lo, spacing) -> np.ndarray:
    """Cell-centred cubic lattice of n_x * n_y * n_z points (x fastest varying last)."""
    total = int(np.prod([max(n, 1) for n in n_per_axis], dtype=object))
    if total > MAX_LATTICE:
        raise SceneError(f"a lattice of {' x '.join(_count(max(n, 1)) for n in n_per_axis)} = "
                         f"{_count(total)} particles is beyond one machine's memory (initial.n "
                         "counts points per axis for lattice scenes)")
    axes = [lo[k] + (np.arange(max(n_per_axis[k], 1)) + 0.5) * spacing[k]
            if n_per_axis[k] > 0 else np.zeros(1) for k in range(3)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def _count(n: int) -> str:
    """A particle count for a message: exact when short; beyond a float's range
    (a box of width 1e300) by its leading digit and its number of digits."""
    if n < 10**6:
        return str(n)
    return f"{n:.3g}" if n < 10**300 else f"~{str(n)[0]}e{len(str(n)) - 1}"


def _cross_section(scene, dx: float, label: str) -> tuple[int, int]:
    """Number of lattice cells of size dx across the periodic y and z extents."""
    d = scene.domain
    counts = []
    for k in (1, 2):
        if k >= d.dim:
            counts.append(0)
            continue
        width = d.box_hi[k] - d.box_lo[k]
        n = width / dx
        if abs(n - round(n)) > 1e-6 * n or round(n) < 1:
            raise SceneError(f"initial: the {label} lattice spacing {dx:g} does not divide the "
                             f"box width {width:g} along axis {k}; adjust domain.box_hi[{k}]")
        counts.append(int(round(n)))
    return counts[0], counts[1]


class ShockTube:
    """Riemann problem along x at x = 0 with equal-mass particles.

    The box is periodic in x, so the tube wraps round: a second, mirrored
    interface at the box ends, far from the central one for t <~ 0.25."""

    kind = "shock_tube"

    @dataclass(frozen=True)
    class Params:
        rho_left: float = param(1.0, "left density", min=0.0, min_exclusive=True)
        p_left: float = param(1.0, "left pressure", min=0.0, min_exclusive=True)
        v_left: float = param(0.0, "left velocity")
        rho_right: float = param(0.125, "right density", min=0.0, min_exclusive=True)
        p_right: float = param(0.1, "right pressure", min=0.0, min_exclusive=True)
        v_right: float = param(0.0, "right velocity")
        n_left: int = param(400, "particles along x in the left half", min=2)

    @staticmethod
    def generate(p: "ShockTube.Params", scene) -> dict:
        d = scene.domain
        if not d.periodic[0] or d.box_lo[0] >= 0.0 or d.box_hi[0] <= 0.0:
            raise SceneError("initial.kind = 'shock_tube' needs domain.periodic[0] = true and a "
                             "box with box_lo[0] < 0 < box_hi[0]")
        for k in range(1, d.dim):
            if not d.periodic[k]:
                raise SceneError(f"initial.kind = 'shock_tube' needs domain.periodic[{k}] = true")
        dim = d.dim
        dxl = -d.box_lo[0] / p.n_left
        dxr = dxl * (p.rho_left / p.rho_right) ** (1.0 / dim)
        n_right = d.box_hi[0] / dxr
        if abs(n_right - round(n_right)) > 1e-6 * n_right:
            raise SceneError(f"initial: the right lattice spacing {dxr:g} does not divide the right "
                             f"length {d.box_hi[0]:g}; adjust n_left or domain.box_hi[0]")
        left = lattice((p.n_left,) + _cross_section(scene, dxl, "left"),
                       (d.box_lo[0], d.box_lo[1], d.box_lo[2]), (dxl,) * 3)
        right = lattice((int(round(n_right)),) + _cross_section(scene, dxr, "right"),
                        (0.0, d.box_lo[1], d.box_lo[2]), (dxr,) * 3)
        pos = np.concatenate([left, right])
        nl = left.shape[0]
        vel = np.zeros_like(pos)
        vel[:nl, 0], vel[nl:, 0] = p.v_left, p.v_right
        mass = np.full(pos.shape[0], p.rho_left * dxl**dim)
        out = {"pos": pos, "vel": vel, "mass": mass}
        if scene.energy_equation:
            u = np.empty(pos.shape[0])
            u[:nl] = internal_energy(scene, p.p_left, p.rho_left)
            u[nl:] = internal_energy(scene, p.p_right, p.rho_right)
            out["u"] = u
        return out


class Sedov:
    """Point explosion: energy E put into the particles near the centre of a
    uniform lattice, weighted by the cubic kernel of width h_inject."""

    kind = "sedov"

    @dataclass(frozen=True)
    class Params:
        n: int = param(24, "lattice points per axis", min=4)
        energy: float = param(1.0, "blast energy E", unit="energy", min=0.0, min_exclusive=True)
        rho: float = param(1.0, "ambient density", min=0.0, min_exclusive=True)
        u_ambient: float = param(1e-5, "ambient specific internal energy", min=0.0,
                                 min_exclusive=True)
        h_inject: float = param(1.2, "width of the injection kernel, in lattice spacings",
                                min=0.5)
        base: str = param("lattice", "particle layout: cubic lattice, or a relaxed glass of n^dim "
                          "particles (3D; no lattice axes, so no octagonal blast)",
                          choices=("lattice", "glass"))

    @staticmethod
    def requirements(p: "Sedov.Params", scene) -> list:
        from parsph.ics.glass import GlassRequest

        return [GlassRequest(p.n**3)] if p.base == "glass" and scene.domain.dim == 3 else []

    @staticmethod
    def generate(p: "Sedov.Params", scene) -> dict:
        d = scene.domain
        if not scene.energy_equation:
            raise SceneError("initial.kind = 'sedov' needs an energy equation ([eos] kind = 'ideal')")
        width = np.array(d.box_hi) - np.array(d.box_lo)
        dx = width[0] / p.n
        n_axes = tuple(p.n if k < d.dim else 0 for k in range(3))
        if p.base == "glass":
            from parsph.ics.glass import glass

            if d.dim != 3:
                raise SceneError("initial.base = 'glass' is 3D only")
            pos = np.array(d.box_lo) + glass(p.n**3) * width[0]
        else:
            pos = lattice(n_axes, d.box_lo, (dx,) * 3)
        centre = np.array([0.5 * (d.box_lo[k] + d.box_hi[k]) if k < d.dim else 0.0
                           for k in range(3)])
        mass = np.full(pos.shape[0], p.rho * dx**d.dim)
        r = np.linalg.norm(pos - centre, axis=1)
        # the kernel's shape at r / h: its 1 / h^dim cancels below and, for a wide
        # kernel (h_inject ~ 1e100), would underflow to zero weights everywhere
        w = kernel_w_array(r / (p.h_inject * dx), 1.0, d.dim, kernel_norm(CUBIC, d.dim),
                           CUBIC) * mass
        u = np.full(pos.shape[0], p.u_ambient)
        u += p.energy * w / (w.sum() * mass)
        return {"pos": pos, "vel": np.zeros_like(pos), "mass": mass, "u": u}


class CollidingStreams:
    """Two uniform slabs meeting head-on at x = 0 with speeds +-mach * c_s
    (the thesis's figure 2.6). Open in x; the other axes must be periodic."""

    kind = "colliding_streams"

    @dataclass(frozen=True)
    class Params:
        mach: float = param(10.0, "speed of each stream in units of its sound speed", min=0.0)
        rho: float = param(1.0, "stream density", min=0.0, min_exclusive=True)
        cs: float = param(0.1, "stream sound speed", min=0.0, min_exclusive=True)
        length: float = param(0.5, "length of each stream along x", min=0.0, min_exclusive=True)
        n: int = param(20, "lattice points along x per stream", min=2)

    @staticmethod
    def generate(p: "CollidingStreams.Params", scene) -> dict:
        d = scene.domain
        if d.periodic[0]:
            raise SceneError("initial.kind = 'colliding_streams' needs domain.periodic[0] = false")
        dx = p.length / p.n
        ny, nz = _cross_section(scene, dx, "stream")
        left = lattice((p.n, ny, nz), (-p.length, d.box_lo[1], d.box_lo[2]), (dx,) * 3)
        right = lattice((p.n, ny, nz), (0.0, d.box_lo[1], d.box_lo[2]), (dx,) * 3)
        pos = np.concatenate([left, right])
        vel = np.zeros_like(pos)
        speed = p.mach * p.cs
        vel[: left.shape[0], 0] = speed
        vel[left.shape[0]:, 0] = -speed
        mass = np.full(pos.shape[0], p.rho * dx**d.dim)
        out = {"pos": pos, "vel": vel, "mass": mass}
        if scene.energy_equation:
            g = scene.eos.gamma
            out["u"] = np.full(pos.shape[0], p.cs**2 / (g * (g - 1.0)))
        return out


class Lattice:
    """Uniform periodic box: a cubic lattice with a small random displacement
    and optional random velocities (the benchmark box)."""

    kind = "lattice"

    @dataclass(frozen=True)
    class Params:
        n: int = param(40, "lattice points per axis", min=1)
        rho: float = param(1.0, "density", min=0.0, min_exclusive=True)
        u: float = param(1.0, "specific internal energy", min=0.0, min_exclusive=True)
        jitter: float = param(0.05, "random displacement, in lattice spacings", min=0.0, max=0.5)
        v_rms: float = param(0.0, "rms of random velocities per axis", min=0.0)
        seed: int = param(1, "random seed", min=0)

    @staticmethod
    def generate(p: "Lattice.Params", scene) -> dict:
        d = scene.domain
        rng = np.random.default_rng(p.seed)
        width = np.array(d.box_hi) - np.array(d.box_lo)
        dx = width[0] / p.n
        pos = lattice(tuple(p.n if k < d.dim else 0 for k in range(3)), d.box_lo, (dx,) * 3)
        active = np.arange(3) < d.dim
        pos += rng.uniform(-p.jitter, p.jitter, pos.shape) * dx * active
        lo, hi = np.array(d.box_lo), np.array(d.box_hi)
        per = np.array(d.periodic)
        pos = np.where(per, lo + np.mod(pos - lo, hi - lo), pos)
        vel = rng.normal(0.0, p.v_rms, pos.shape) * active if p.v_rms > 0 else np.zeros_like(pos)
        out = {"pos": pos, "vel": vel, "mass": np.full(pos.shape[0], p.rho * dx**d.dim)}
        if scene.energy_equation:
            out["u"] = np.full(pos.shape[0], p.u)
        return out


class RandomSphere:
    """Particles drawn uniformly in a ball, with random velocities and
    energies: an isolated, asymmetric test body (momentum conservation)."""

    kind = "random_sphere"

    @dataclass(frozen=True)
    class Params:
        n: int = param(2000, "number of particles", min=1)
        radius: float = param(1.0, "radius of the ball", min=0.0, min_exclusive=True)
        mass: float = param(1.0, "total mass", min=0.0, min_exclusive=True)
        v_rms: float = param(0.3, "rms of random velocities per axis", min=0.0)
        rotation: float = param(0.5, "solid-body angular velocity about z", min=0.0)
        u: float = param(0.5, "mean specific internal energy (uniform spread +-50%)", min=0.0,
                         min_exclusive=True)
        seed: int = param(1, "random seed", min=0)

    @staticmethod
    def generate(p: "RandomSphere.Params", scene) -> dict:
        dim = scene.domain.dim
        rng = np.random.default_rng(p.seed)
        pos = np.zeros((p.n, 3))
        k = 0
        while k < p.n:
            x = rng.uniform(-1.0, 1.0, (p.n, dim))
            x = x[np.sum(x * x, axis=1) < 1.0][: p.n - k]
            pos[k:k + x.shape[0], :dim] = x * p.radius
            k += x.shape[0]
        vel = np.zeros_like(pos)
        vel[:, :dim] = rng.normal(0.0, p.v_rms, (p.n, dim))
        if dim >= 2:
            vel[:, 0] -= p.rotation * pos[:, 1]
            vel[:, 1] += p.rotation * pos[:, 0]
        out = {"pos": pos, "vel": vel, "mass": np.full(p.n, p.mass / p.n)}
        if scene.energy_equation:
            out["u"] = p.u * rng.uniform(0.5, 1.5, p.n)
        return out


class Noh:
    """Noh (1987) implosion: a uniform cold ball of gas falling in at speed v0
    everywhere. An accretion shock moves out at v0 (gamma - 1) / 2 behind which
    the gas is at rest at density rho0 ((gamma + 1) / (gamma - 1))^dim (64 for
    gamma = 5/3 in 3D); see :mod:`parsph.analysis.noh`."""

    kind = "noh"

    @dataclass(frozen=True)
    class Params:
        n: int = param(20000, "number of particles (a lattice ball)", min=10)
        radius: float = param(1.0, "radius of the ball", min=0.0, min_exclusive=True)
        rho: float = param(1.0, "initial density", min=0.0, min_exclusive=True)
        v0: float = param(1.0, "infall speed", min=0.0, min_exclusive=True)
        u: float = param(1e-6, "initial specific internal energy (cold)", min=0.0,
                         min_exclusive=True)
        seed: int = param(1, "seed of the random lattice orientation", min=0)

    @staticmethod
    def generate(p: "Noh.Params", scene) -> dict:
        from parsph.ics.gravitating import lattice_ball

        if scene.domain.dim != 3 or any(scene.domain.periodic):
            raise SceneError("initial.kind = 'noh' is a 3D, open-boundary test: set dim = 3 and "
                             "no periodic axis")
        if not scene.energy_equation:
            raise SceneError("initial.kind = 'noh' needs an energy equation ([eos] kind = 'ideal')")
        pos = lattice_ball(p.n, p.seed) * p.radius
        r = np.linalg.norm(pos, axis=1)
        vel = -p.v0 * pos / np.where(r > 0, r, 1.0)[:, None]
        mass = np.full(p.n, p.rho * 4.0 / 3.0 * math.pi * p.radius**3 / p.n)
        return {"pos": pos, "vel": vel, "mass": mass, "u": np.full(p.n, p.u)}
