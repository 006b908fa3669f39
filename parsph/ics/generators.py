"""The generators of the first scene catalogue: shock tubes, Sedov blast,
colliding streams, a perturbed lattice and a random sphere."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsph.errors import SceneError
from parsph.kernels import CUBIC, kernel_norm, kernel_w_array
from parsph.ics.lattice import lattice, lattice_ball, lattice_size
from parsph.ics.share import MAX_PARTICLES, WHOLE, Share, chunk_sum, normals, segments, uniforms, with_ids
from parsph.params import param


def internal_energy(scene, p: np.ndarray | float, rho: np.ndarray | float):
    """u = P / ((gamma - 1) rho) for an ideal gas."""
    return np.asarray(p / ((scene.eos.gamma - 1.0) * rho), dtype=float)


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
    def generate(p: "ShockTube.Params", scene, share: Share = WHOLE) -> dict:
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
        pos, which, lo = lattice_slabs(
            [((p.n_left,) + _cross_section(scene, dxl, "left"),
              (d.box_lo[0], d.box_lo[1], d.box_lo[2]), (dxl,) * 3),
             ((int(round(n_right)),) + _cross_section(scene, dxr, "right"),
              (0.0, d.box_lo[1], d.box_lo[2]), (dxr,) * 3)], share)
        vel = np.zeros_like(pos)
        vel[:, 0] = np.array([p.v_left, p.v_right])[which]
        out = {"pos": pos, "vel": vel, "mass": np.full(pos.shape[0], p.rho_left * dxl**dim)}
        if scene.energy_equation:
            out["u"] = internal_energy(scene, np.array([p.p_left, p.p_right]),
                                       np.array([p.rho_left, p.rho_right]))[which]
        return with_ids(out, lo)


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
    def generate(p: "Sedov.Params", scene, share: Share = WHOLE) -> dict:
        d = scene.domain
        if not scene.energy_equation:
            raise SceneError("initial.kind = 'sedov' needs an energy equation ([eos] kind = 'ideal')")
        if p.base == "glass" and d.dim != 3:
            raise SceneError("initial.base = 'glass' is 3D only")
        dx = (d.box_hi[0] - d.box_lo[0]) / p.n
        n = p.n ** d.dim
        lo, hi = share.rows(n)
        mass = p.rho * dx**d.dim
        # E is shared in proportion to the kernel weights: their sum over all
        # particles is streamed, the same on every rank
        w_sum = chunk_sum(lambda a, b: _sedov_weights(p, scene, a, b)[1], n)
        pos, w = _sedov_weights(p, scene, lo, hi)
        u = p.u_ambient + p.energy * w / (w_sum * mass)
        return with_ids({"pos": pos, "vel": np.zeros_like(pos),
                         "mass": np.full(hi - lo, mass), "u": u}, lo)


def _sedov_weights(p: "Sedov.Params", scene, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows a..b of the Sedov particles and their injection weights."""
    d = scene.domain
    width = d.box_hi[0] - d.box_lo[0]
    dx = width / p.n
    if p.base == "glass":
        from parsph.ics.glass import glass

        pos = np.array(d.box_lo) + glass(p.n**3, lo=a, hi=b) * width
    else:
        pos = lattice(tuple(p.n if k < d.dim else 0 for k in range(3)), d.box_lo, (dx,) * 3,
                      a, b)
    centre = np.array([0.5 * (d.box_lo[k] + d.box_hi[k]) if k < d.dim else 0.0
                       for k in range(3)])
    r = np.linalg.norm(pos - centre, axis=1)
    # the kernel's shape at r / h: its 1 / h^dim cancels in u and, for a wide
    # kernel (h_inject ~ 1e100), would underflow to zero weights everywhere
    w = kernel_w_array(r / (p.h_inject * dx), 1.0, d.dim, kernel_norm(CUBIC, d.dim), CUBIC)
    return pos, w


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
    def generate(p: "CollidingStreams.Params", scene, share: Share = WHOLE) -> dict:
        d = scene.domain
        if d.periodic[0]:
            raise SceneError("initial.kind = 'colliding_streams' needs domain.periodic[0] = false")
        dx = p.length / p.n
        ny, nz = _cross_section(scene, dx, "stream")
        pos, which, lo = lattice_slabs([((p.n, ny, nz), (-p.length, d.box_lo[1], d.box_lo[2]),
                                         (dx,) * 3),
                                        ((p.n, ny, nz), (0.0, d.box_lo[1], d.box_lo[2]),
                                         (dx,) * 3)], share)
        vel = np.zeros_like(pos)
        speed = p.mach * p.cs
        vel[:, 0] = np.array([speed, -speed])[which]
        out = {"pos": pos, "vel": vel, "mass": np.full(pos.shape[0], p.rho * dx**d.dim)}
        if scene.energy_equation:
            g = scene.eos.gamma
            out["u"] = np.full(pos.shape[0], p.cs**2 / (g * (g - 1.0)))
        return with_ids(out, lo)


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
    def generate(p: "Lattice.Params", scene, share: Share = WHOLE) -> dict:
        d = scene.domain
        dx = (d.box_hi[0] - d.box_lo[0]) / p.n
        shape = tuple(p.n if k < d.dim else 0 for k in range(3))
        lo, hi = share.rows(lattice_size(shape))
        pos = lattice(shape, d.box_lo, (dx,) * 3, lo, hi)
        active = np.arange(3) < d.dim
        # the jitter is default_rng(seed).uniform(-jitter, jitter, (n, 3)), row by row
        pos += (-p.jitter + 2.0 * p.jitter * uniforms(p.seed, 0, lo, hi, 3)) * dx * active
        box_lo, box_hi = np.array(d.box_lo), np.array(d.box_hi)
        pos = np.where(np.array(d.periodic), box_lo + np.mod(pos - box_lo, box_hi - box_lo), pos)
        vel = p.v_rms * normals(p.seed, 1, lo, hi, 3) * active if p.v_rms > 0 else \
            np.zeros_like(pos)
        out = {"pos": pos, "vel": vel, "mass": np.full(hi - lo, p.rho * dx**d.dim)}
        if scene.energy_equation:
            out["u"] = np.full(hi - lo, p.u)
        return with_ids(out, lo)


class RandomSphere:
    """Particles drawn uniformly in a ball, with random velocities and
    energies: an isolated, asymmetric test body (momentum conservation)."""

    kind = "random_sphere"

    @dataclass(frozen=True)
    class Params:
        n: int = param(2000, "number of particles", min=1, max=MAX_PARTICLES)
        radius: float = param(1.0, "radius of the ball", min=0.0, min_exclusive=True)
        mass: float = param(1.0, "total mass", min=0.0, min_exclusive=True)
        v_rms: float = param(0.3, "rms of random velocities per axis", min=0.0)
        rotation: float = param(0.5, "solid-body angular velocity about z", min=0.0)
        u: float = param(0.5, "mean specific internal energy (uniform spread +-50%)", min=0.0,
                         min_exclusive=True)
        seed: int = param(1, "random seed", min=0)

    @staticmethod
    def generate(p: "RandomSphere.Params", scene, share: Share = WHOLE) -> dict:
        dim = scene.domain.dim
        lo, hi = share.rows(p.n)
        # uniform in the ball without rejection (so that each particle's draws are its
        # own): an isotropic direction (normalised normals) at radius u^(1/dim)
        x = normals(p.seed, 0, lo, hi, dim)
        x *= (uniforms(p.seed, 1, lo, hi, 1) ** (1.0 / dim) / np.linalg.norm(x, axis=1)[:, None])
        pos = np.zeros((hi - lo, 3))
        pos[:, :dim] = x * p.radius
        vel = np.zeros_like(pos)
        vel[:, :dim] = p.v_rms * normals(p.seed, 2, lo, hi, dim)
        if dim >= 2:
            vel[:, 0] -= p.rotation * pos[:, 1]
            vel[:, 1] += p.rotation * pos[:, 0]
        out = {"pos": pos, "vel": vel, "mass": np.full(hi - lo, p.mass / p.n)}
        if scene.energy_equation:
            out["u"] = p.u * (0.5 + uniforms(p.seed, 3, lo, hi, 1)[:, 0])
        return with_ids(out, lo)


class Noh:
    """Noh (1987) implosion: a uniform cold ball of gas falling in at speed v0
    everywhere. An accretion shock moves out at v0 (gamma - 1) / 2 behind which
    the gas is at rest at density rho0 ((gamma + 1) / (gamma - 1))^dim (64 for
    gamma = 5/3 in 3D); see :mod:`parsph.analysis.noh`."""

    kind = "noh"

    @dataclass(frozen=True)
    class Params:
        n: int = param(20000, "number of particles (a lattice ball)", min=10, max=MAX_PARTICLES)
        radius: float = param(1.0, "radius of the ball", min=0.0, min_exclusive=True)
        rho: float = param(1.0, "initial density", min=0.0, min_exclusive=True)
        v0: float = param(1.0, "infall speed", min=0.0, min_exclusive=True)
        u: float = param(1e-6, "initial specific internal energy (cold)", min=0.0,
                         min_exclusive=True)
        seed: int = param(1, "seed of the random lattice orientation", min=0)

    @staticmethod
    def generate(p: "Noh.Params", scene, share: Share = WHOLE) -> dict:
        if scene.domain.dim != 3 or any(scene.domain.periodic):
            raise SceneError("initial.kind = 'noh' is a 3D, open-boundary test: set dim = 3 and "
                             "no periodic axis")
        if not scene.energy_equation:
            raise SceneError("initial.kind = 'noh' needs an energy equation ([eos] kind = 'ideal')")
        lo, hi = share.rows(p.n)
        pos = lattice_ball(p.n, p.seed, lo, hi) * p.radius
        r = np.linalg.norm(pos, axis=1)
        vel = -p.v0 * pos / np.where(r > 0, r, 1.0)[:, None]
        mass = np.full(hi - lo, p.rho * 4.0 / 3.0 * math.pi * p.radius**3 / p.n)
        return with_ids({"pos": pos, "vel": vel, "mass": mass, "u": np.full(hi - lo, p.u)}, lo)


def lattice_slabs(slabs: list[tuple], share: Share) -> tuple[np.ndarray, np.ndarray, int]:
    """This share's rows of lattices (shape, origin, spacing) one after the other:
    their positions, the slab of each row, the first global row."""
    counts = [lattice_size(shape) for shape, _, _ in slabs]
    lo, hi = share.rows(sum(counts))
    parts = [lattice(*slab, a, b) for slab, (a, b) in zip(slabs, segments(counts, lo, hi))]
    which = np.concatenate([np.full(len(x), i) for i, x in enumerate(parts)])
    return np.concatenate(parts), which, lo
