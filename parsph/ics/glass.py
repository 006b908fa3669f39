"""Relaxed glass: particles in a periodic unit cube with no lattice directions
and almost no density noise, the start for uniform media and for stretched
spheres (a lattice has preferred axes, e.g. the octagonal Sedov blast).

A glass is made by :mod:`parsph.prepare.glass` (random points repel each
other through SPH pressure, velocities damped after every step) and stored
(``$PARSPH_CACHE`` or ``~/.cache/parsph``, one HDF5 file per (particles,
neighbours, seed)). This module only names, reads and writes those files: a
generator asked for a glass that is not stored raises a SceneError that says
how to make it. A stored file that cannot be read counts as not stored (see
:meth:`GlassRequest.stored`): preparation makes it again and overwrites it."""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from parsph.errors import H5_ERRORS, SceneError, h5_why
from parsph.ics.share import MAX_PARTICLES, WHOLE, Share, uniforms, with_ids
from parsph.params import param

#: how to make what a generator finds missing (one line, for the error message)
PREPARE_HINT = ("make it with 'parsph prepare SCENE' ('parsph run' does it too) or, in "
                "Python, parsph.prepare.simulation(scene)")
#: the unreadable glasses this process has said so of (once each)
_said_unreadable: set[str] = set()


def cache_root() -> Path:
    """Where relaxed initial conditions are stored: ``$PARSPH_CACHE`` or ~/.cache/parsph."""
    return Path(os.environ.get("PARSPH_CACHE", Path.home() / ".cache" / "parsph"))


def cache_dir() -> Path:
    return cache_root() / "glass"


def unreadable(path: Path) -> str | None:
    """Why the glass file at ``path`` cannot be read, None if it can: it opens, its
    Coordinates are an (N, 3) array and their first and last rows read (metadata
    only: a glass may be large, and its values carry no checksum)."""
    try:
        with h5py.File(path, "r") as f:
            d = f["Coordinates"]
            if len(d.shape or ()) != 2 or d.shape[1] != 3 or d.shape[0] == 0:
                return f"Coordinates of shape {d.shape}"
            _ = d[:1], d[-1:]  # the data lie within the file
    except H5_ERRORS as exc:
        return h5_why(exc)
    return None


def glass_path(n: int, n_neigh: int, seed: int) -> Path:
    return cache_dir() / f"glass_{n}_nn{n_neigh}_seed{seed}.h5"


@dataclass(frozen=True)
class GlassRequest:
    """A stored glass of n particles relaxed with n_neigh neighbours from the
    random start of this seed."""

    n: int
    n_neigh: int = 50
    seed: int = 1

    @property
    def path(self) -> Path:
        return glass_path(self.n, self.n_neigh, self.seed)

    def describe(self) -> str:
        return f"a glass of {self.n} particles (n_neigh {self.n_neigh}, seed {self.seed})"

    def stored(self) -> bool:
        """Whether the glass is stored and readable: a file cut short (a full disk, a
        killed job) or damaged counts as not stored, so preparation (on rank 0) makes
        it again and overwrites it; the first such check in a process says so."""
        path = self.path
        if not path.is_file():
            return False
        why = unreadable(path)
        if why is not None and str(path) not in _said_unreadable:
            _said_unreadable.add(str(path))
            print(f"parsph: the cached glass {path} is unreadable ({why}); making it again",
                  file=sys.stderr, flush=True)
        return why is None


def missing(what: str, path: Path) -> SceneError:
    """The error of a generator whose prepared input is not stored."""
    return SceneError(f"initial conditions need {what}, which is not prepared yet "
                      f"(no {path}): {PREPARE_HINT}")


def glass(n: int, n_neigh: int = 50, seed: int = 1, lo: int = 0,
          hi: int | None = None) -> np.ndarray:
    """Rows lo..hi (default: all) of the stored glass (positions in [0, 1)^3, in
    particle-ID order), read as one hyperslab."""
    req = GlassRequest(n, n_neigh, seed)
    if not req.path.exists():
        raise missing(req.describe(), req.path)
    try:
        with h5py.File(req.path, "r") as f:
            d = f["Coordinates"]
            if d.shape != (n, 3):
                raise ValueError(f"Coordinates of shape {d.shape}, expected ({n}, 3)")
            return d[lo:n if hi is None else hi]
    except H5_ERRORS as exc:  # e.g. under --no-prepare, which makes nothing
        raise SceneError(f"the cached glass {req.path} is unreadable "
                         f"({h5_why(exc)}): delete it, and 'parsph run' "
                         "or 'parsph prepare SCENE' makes it again") from None


def write_glass(path: Path, pos: np.ndarray, noise: list[float]) -> None:
    """Store a relaxed glass: its positions and the density noise after each step."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    with h5py.File(tmp, "w") as f:
        f["Coordinates"] = pos
        f.attrs["density_noise"] = noise[-1]
        f.attrs["relaxation_steps"] = len(noise) - 1
    tmp.replace(path)  # complete files only, even with two jobs storing at once


class RandomBox:
    """Uniform random points in the periodic box (the raw material of a glass)."""

    kind = "random_box"

    @dataclass(frozen=True)
    class Params:
        n: int = param(4096, "number of particles", min=1, max=MAX_PARTICLES)
        rho: float = param(1.0, "density", min=0.0, min_exclusive=True)
        u: float = param(1.0, "specific internal energy", min=0.0, min_exclusive=True)
        seed: int = param(1, "random seed", min=0)

    @staticmethod
    def generate(p: "RandomBox.Params", scene, share: Share = WHOLE) -> dict:
        lo, hi = share.rows(p.n)  # rows of default_rng(seed).uniform(size=(n, 3))
        return _fill_box(uniforms(p.seed, 0, lo, hi, 3), p, scene, RandomBox.kind, lo)


class Glass:
    """A relaxed glass filling the (cubic, periodic) box: stored after the first
    relaxation and reused."""

    kind = "glass"

    @dataclass(frozen=True)
    class Params:
        n: int = param(4096, "number of particles", min=8, max=MAX_PARTICLES)
        rho: float = param(1.0, "density", min=0.0, min_exclusive=True)
        u: float = param(1.0, "specific internal energy", min=0.0, min_exclusive=True)
        n_neigh: int = param(50, "neighbour number of the relaxation", min=8)
        seed: int = param(1, "seed of the random start", min=0)

    @staticmethod
    def requirements(p: "Glass.Params", scene) -> list:
        return [GlassRequest(p.n, p.n_neigh, p.seed)]

    @staticmethod
    def generate(p: "Glass.Params", scene, share: Share = WHOLE) -> dict:
        lo, hi = share.rows(p.n)
        return _fill_box(glass(p.n, p.n_neigh, p.seed, lo, hi), p, scene, Glass.kind, lo)


def _fill_box(unit: np.ndarray, p, scene, kind: str, lo: int) -> dict:
    """Rows lo.. of p.n particles from their unit-cube positions."""
    d = scene.domain
    box_lo, box_hi = np.array(d.box_lo), np.array(d.box_hi)
    width = box_hi - box_lo
    if d.dim != 3 or not all(d.periodic) or not np.allclose(width, width[0]):
        raise SceneError(f"initial.kind = '{kind}' fills a "
                         "periodic cube: set dim = 3, periodic = [true, true, true] and equal "
                         "box sides")
    pos = box_lo + unit * width[0]
    out = {"pos": pos, "vel": np.zeros_like(pos),
           "mass": np.full(pos.shape[0], p.rho * width[0] ** 3 / p.n)}
    if scene.energy_equation:
        out["u"] = np.full(pos.shape[0], p.u)
    return with_ids(out, lo)
