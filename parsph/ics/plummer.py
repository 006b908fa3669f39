"""The Plummer sphere: an N-body model in equilibrium, every particle's radius
and speed drawn from its own uniforms (inverse distributions, no rejection)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from parsph.errors import SceneError
from parsph.ics.gravitating import _require_gravity
from parsph.ics.share import MAX_PARTICLES, WHOLE, Share, chunk_mean, directions, uniforms, with_ids
from parsph.params import param


class Plummer:
    """Plummer sphere in equilibrium (Aarseth, Henon & Wielen 1974), N-body
    units G = M = 1, scale length 3 pi / 16 (total energy -1/4), centred."""

    kind = "plummer"

    @dataclass(frozen=True)
    class Params:
        n: int = param(2000, "number of particles", min=2, max=MAX_PARTICLES)
        r_max: float = param(10.0, "cut-off radius in units of the scale length", min=1.0)
        seed: int = param(1, "random seed", min=0)

    @staticmethod
    def generate(p: "Plummer.Params", scene, share: Share = WHOLE) -> dict:
        _require_gravity(scene, "plummer")
        if scene.energy_equation:
            raise SceneError("initial.kind = 'plummer' is a gravity-only N-body model: "
                             "remove [hydro] and [eos]")
        lo, hi = share.rows(p.n)
        # the centre of mass and its velocity, streamed over all particles
        centre = chunk_mean(lambda a, b: np.hstack(_plummer(p, a, b)), p.n)
        pos, vel = _plummer(p, lo, hi)
        return with_ids({"pos": pos - centre[:3], "vel": vel - centre[3:],
                         "mass": np.full(hi - lo, 1.0 / p.n)}, lo)


def _plummer(p: "Plummer.Params", lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows lo..hi of the Plummer sphere before centring: r from the inverse of
    M(<r), q = v / v_esc from the inverse of its distribution, isotropic
    directions; each particle's draws its own (uniform streams 0..3)."""
    a = 3.0 * math.pi / 16.0
    x_max = (1.0 + 1.0 / p.r_max**2) ** -1.5
    X = x_max * uniforms(p.seed, 0, lo, hi, 1)[:, 0]
    with np.errstate(divide="ignore"):
        r = a / np.sqrt(X ** (-2.0 / 3.0) - 1.0)
    pos = directions(p.seed, 1, lo, hi) * r[:, None]
    q = np.interp(uniforms(p.seed, 2, lo, hi, 1)[:, 0], *_q_table())
    v_esc = math.sqrt(2.0) * (1.0 + (r / a) ** 2) ** -0.25 / math.sqrt(a)
    return pos, directions(p.seed, 3, lo, hi) * (q * v_esc)[:, None]


@lru_cache(maxsize=1)
def _q_table(points: int = 1 << 14) -> tuple[np.ndarray, np.ndarray]:
    """The cumulative distribution of q = v / v_esc, g(q) ~ q^2 (1 - q^2)^(7/2),
    and its q (trapezoids on a fine grid): np.interp(u, *table) inverts it."""
    q = np.linspace(0.0, 1.0, points)
    g = q**2 * (1.0 - q**2) ** 3.5
    cdf = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]))))
    return cdf / cdf[-1], q
