"""Relaxed glass: particles in a periodic unit cube with no lattice directions
and almost no density noise, the start for uniform media and for stretched
spheres (a lattice has preferred axes, e.g. the octagonal Sedov blast).

A glass is made by letting random points repel each other through SPH
pressure (isothermal gas in a periodic box, no viscosity) while the
velocities are damped after every step, until the rms density deviation stops
falling. It is stored (``$PARSPH_CACHE`` or ``~/.cache/parsph``, one HDF5 file
per (particles, neighbours, seed)) and reused: the next request for the same
glass reads the file instead of relaxing again."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from parsph.params import param

#: velocity factor applied after each relaxation step
DAMPING = 0.5


def cache_root() -> Path:
    """Where relaxed initial conditions are stored: ``$PARSPH_CACHE`` or ~/.cache/parsph."""
    return Path(os.environ.get("PARSPH_CACHE", Path.home() / ".cache" / "parsph"))


def cache_dir() -> Path:
    return cache_root() / "glass"


def glass_path(n: int, n_neigh: int, seed: int) -> Path:
    return cache_dir() / f"glass_{n}_nn{n_neigh}_seed{seed}.h5"


def density_noise(store) -> float:
    rho = store["rho"]
    return float(np.std(rho) / np.mean(rho))


def relax(n: int, n_neigh: int = 50, seed: int = 1, max_steps: int = 300,
          tolerance: float = 0.01) -> tuple[np.ndarray, list[float]]:
    """Positions of a relaxed n-particle glass in [0, 1)^3 and the density noise
    after each step (stops when 10 steps improve it by less than ``tolerance``)."""
    import tempfile

    from mpi4py import MPI

    from parsph.engine import Simulation
    from parsph.scene import build_scene

    raw = {"run": {"name": "glass", "t_end": 1e9, "snapshots": False, "output_every": 0},
           "domain": {"dim": 3, "periodic": [True] * 3},
           "initial": {"kind": "random_box", "n": n, "seed": seed},
           "hydro": {"n_neigh": n_neigh}, "eos": {"kind": "isothermal", "cs": 1.0}}
    with tempfile.TemporaryDirectory() as tmp:
        sim = Simulation(build_scene(raw), comm=MPI.COMM_SELF, out_dir=tmp, quiet=True)
        sim.initialise()
        noise = [density_noise(sim.store)]
        for _ in range(max_steps):
            sim.step()
            sim.store["vel"] *= DAMPING
            noise.append(density_noise(sim.store))
            if len(noise) > 10 and noise[-11] - noise[-1] < tolerance * noise[-11]:
                break
        order = np.argsort(sim.store["id"])
        return sim.store["pos"][order].copy(), noise


def glass(n: int, n_neigh: int = 50, seed: int = 1) -> np.ndarray:
    """The stored glass, relaxed first if it is not stored yet."""
    path = glass_path(n, n_neigh, seed)
    if path.exists():
        with h5py.File(path, "r") as f:
            return f["Coordinates"][...]
    pos, noise = relax(n, n_neigh, seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    with h5py.File(tmp, "w") as f:
        f["Coordinates"] = pos
        f.attrs["density_noise"] = noise[-1]
        f.attrs["relaxation_steps"] = len(noise) - 1
    tmp.replace(path)  # complete files only, even with two processes relaxing at once
    return pos


class RandomBox:
    """Uniform random points in the periodic box (the raw material of a glass)."""

    kind = "random_box"

    @dataclass(frozen=True)
    class Params:
        n: int = param(4096, "number of particles", min=1)
        rho: float = param(1.0, "density", min=0.0, min_exclusive=True)
        u: float = param(1.0, "specific internal energy", min=0.0, min_exclusive=True)
        seed: int = param(1, "random seed", min=0)

    @staticmethod
    def generate(p: "RandomBox.Params", scene) -> dict:
        return _fill_box(np.random.default_rng(p.seed).uniform(size=(p.n, 3)), p, scene,
                         RandomBox.kind)


class Glass:
    """A relaxed glass filling the (cubic, periodic) box: stored after the first
    relaxation and reused."""

    kind = "glass"

    @dataclass(frozen=True)
    class Params:
        n: int = param(4096, "number of particles", min=8)
        rho: float = param(1.0, "density", min=0.0, min_exclusive=True)
        u: float = param(1.0, "specific internal energy", min=0.0, min_exclusive=True)
        n_neigh: int = param(50, "neighbour number of the relaxation", min=8)
        seed: int = param(1, "seed of the random start", min=0)

    @staticmethod
    def generate(p: "Glass.Params", scene) -> dict:
        return _fill_box(glass(p.n, p.n_neigh, p.seed), p, scene, Glass.kind)


def _fill_box(unit: np.ndarray, p, scene, kind: str) -> dict:
    from parsph.errors import SceneError

    d = scene.domain
    lo, hi = np.array(d.box_lo), np.array(d.box_hi)
    width = hi - lo
    if d.dim != 3 or not all(d.periodic) or not np.allclose(width, width[0]):
        raise SceneError(f"initial.kind = '{kind}' fills a "
                         "periodic cube: set dim = 3, periodic = [true, true, true] and equal "
                         "box sides")
    pos = lo + unit * width[0]
    out = {"pos": pos, "vel": np.zeros_like(pos),
           "mass": np.full(pos.shape[0], p.rho * width[0] ** 3 / pos.shape[0])}
    if scene.energy_equation:
        out["u"] = np.full(pos.shape[0], p.u)
    return out
