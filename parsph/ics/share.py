"""One rank's share of a generator's particles, and the tools that make any row
of a particle set without the others: random draws addressed by particle index,
segments of concatenated components, sums streamed over fixed chunks.

Rank r of P generates the rows [r n // P, (r + 1) n // P) of the whole set, bit
for bit the rows the whole set has: every value of a row is a function of its
global index (and of small tables every rank computes alike), never of which
rows are generated with it."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

#: the most particles a generator makes (each rank its own rows; beyond 10^11,
#: some 20 TB of particle data, a count is a typo)
MAX_PARTICLES = 10**11
#: rows of the fixed chunks a sum over all particles is streamed in: the same
#: chunks, summed in the same order, on every rank and for every rank count
CHUNK = 1 << 16


@dataclass(frozen=True)
class Share:
    """Rank ``rank`` of ``size``: which rows of a particle set it generates."""

    rank: int = 0
    size: int = 1

    def rows(self, n: int) -> tuple[int, int]:
        return self.rank * n // self.size, (self.rank + 1) * n // self.size


WHOLE = Share(0, 1)


def uniforms(seed: int, key: int, lo: int, hi: int, width: int) -> np.ndarray:
    """Rows lo..hi of the (n, width) uniform [0, 1) draws of stream ``key`` of a
    seed: the same bits as those rows of ``default_rng(seed).uniform(size=(n,
    width))`` for key 0 (every draw takes one step of PCG64, so the generator is
    advanced past the rows before lo); other keys are independent streams."""
    seq = np.random.SeedSequence(seed) if key == 0 else \
        np.random.SeedSequence(seed, spawn_key=(key,))
    bits = np.random.PCG64(seq)
    bits.advance(width * lo)
    return np.random.Generator(bits).uniform(size=(hi - lo, width))


def normals(seed: int, key: int, lo: int, hi: int, width: int) -> np.ndarray:
    """Standard normal draws of rows lo..hi, by Box-Muller from two uniforms
    per value (numpy's normal sampler rejects, so its n-th value has no address)."""
    u = uniforms(seed, key, lo, hi, 2 * width)
    return np.sqrt(-2.0 * np.log1p(-u[:, :width])) * np.cos(2.0 * np.pi * u[:, width:])


def directions(seed: int, key: int, lo: int, hi: int) -> np.ndarray:
    """Isotropic unit vectors (3D) of rows lo..hi: z = cos(theta) uniform in
    [-1, 1) and the azimuth uniform (Archimedes), from two uniforms each."""
    u = uniforms(seed, key, lo, hi, 2)
    z = 2.0 * u[:, 0] - 1.0
    s = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    phi = 2.0 * np.pi * u[:, 1]
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def segments(counts: list[int], lo: int, hi: int) -> list[tuple[int, int]]:
    """The rows of each of several concatenated components (``counts`` rows
    each) that fall in the global rows [lo, hi), in each component's own rows."""
    out, start = [], 0
    for c in counts:
        out.append((min(max(lo - start, 0), c), min(max(hi - start, 0), c)))
        start += c
    return out


def joined(parts: list[dict]) -> dict:
    """Components' rows concatenated field by field, in component order."""
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def chunk_sum(rows: Callable[[int, int], np.ndarray], n: int) -> np.ndarray:
    """Sum over axis 0 of rows(a, b) for all n rows, streamed over the fixed
    chunks of CHUNK rows: O(CHUNK) memory, and the same bits on every rank."""
    total = None
    for a in range(0, n, CHUNK):
        s = rows(a, min(a + CHUNK, n)).sum(axis=0)
        total = s if total is None else total + s
    return total


def chunk_mean(rows: Callable[[int, int], np.ndarray], n: int) -> np.ndarray:
    """Mean over all n rows of rows(a, b) (see :func:`chunk_sum`)."""
    return chunk_sum(rows, n) / n


def sliced(data: dict, lo: int, hi: int) -> dict:
    """Rows lo..hi of a whole particle set (for the generators that build it whole)."""
    return {k: np.array(v[lo:hi]) for k, v in data.items()}


def with_ids(out: dict, lo: int) -> dict:
    """The rows with their IDs: the global generation index."""
    out["id"] = np.arange(lo, lo + out["mass"].shape[0], dtype=np.int64)
    return out
