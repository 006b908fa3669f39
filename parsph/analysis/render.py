"""SPH interpolation of particles onto image grids (numba; serial scatter, so
no two threads ever write one pixel).

column:  Sigma(x, y) = sum_j m_j F(R_j / h_j) / h_j^2, with F the M4 kernel
         integrated along the line of sight (tabulated once, normalised so
         that its integral over the plane is one);
slice:   rho(x, y, z0) = sum_j m_j W(|r - r_j|, h_j) in the plane z = z0;
map2d:   rho(x, y) = sum_j m_j W2D(|r - r_j|, h_j) for 2D runs.
With ``values`` q_j, any of them becomes the mass-weighted mean of q along the
line of sight (or in the plane), sum_j m_j q_j K_j / sum_j m_j K_j: the
temperature or the molecular fraction of the gas one sees there.
A particle's h is raised to half a pixel so that no particle falls between
pixels.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from parsph.kernels import CUBIC, kernel_norm, w_shape

TABLE_SIZE = 1024


@lru_cache(maxsize=1)
def column_table() -> np.ndarray:
    """F(q) on q = 0 .. 2 (TABLE_SIZE points) for the 3D M4 kernel with h = 1."""
    q = np.linspace(0.0, 2.0, TABLE_SIZE)
    s = np.linspace(0.0, 2.0, 4001)
    r = np.sqrt(q[:, None] ** 2 + s[None, :] ** 2)
    w = np.vectorize(lambda x: w_shape(x, CUBIC))(r) * kernel_norm(CUBIC, 3)
    F = 2.0 * np.trapezoid(w, s, axis=1)
    F[-1] = 0.0
    # renormalise the tabulation: int F 2 pi q dq = 1
    return F / np.trapezoid(F * 2.0 * np.pi * q, q)


@njit(cache=True)
def _scatter(img, x0, y0, dpix, px, py, pz, mass, h, mode, table, norm):
    """mode 0: column (table); 1: slice through pz = 0 (3D kernel); 2: 2D map."""
    ny, nx = img.shape
    nt = table.size
    for j in range(px.size):
        hj = max(h[j], 0.5 * dpix)
        if mode == 1:
            if abs(pz[j]) >= 2.0 * hj:
                continue
            reach = math.sqrt(4.0 * hj * hj - pz[j] * pz[j])
        else:
            reach = 2.0 * hj
        i0 = max(int((px[j] - reach - x0) / dpix), 0)
        i1 = min(int((px[j] + reach - x0) / dpix) + 1, nx)
        k0 = max(int((py[j] - reach - y0) / dpix), 0)
        k1 = min(int((py[j] + reach - y0) / dpix) + 1, ny)
        hinv = 1.0 / hj
        for k in range(k0, k1):
            dy = y0 + (k + 0.5) * dpix - py[j]
            for i in range(i0, i1):
                dx = x0 + (i + 0.5) * dpix - px[j]
                if mode == 0:
                    q = math.sqrt(dx * dx + dy * dy) * hinv
                    if q < 2.0:
                        t = q * (nt - 1) / 2.0
                        a = int(t)
                        f = t - a
                        val = table[a] * (1.0 - f) + (table[a + 1] * f if a + 1 < nt else 0.0)
                        img[k, i] += mass[j] * val * hinv * hinv
                elif mode == 1:
                    q = math.sqrt(dx * dx + dy * dy + pz[j] * pz[j]) * hinv
                    img[k, i] += mass[j] * norm * hinv * hinv * hinv * w_shape(q, 0)
                else:
                    q = math.sqrt(dx * dx + dy * dy) * hinv
                    img[k, i] += mass[j] * norm * hinv * hinv * w_shape(q, 0)


def default_extent(pos: np.ndarray, axis: int = 2) -> tuple[float, float, float, float]:
    """A square window around every particle, seen along ``axis``, padded by 2%."""
    a, b = [k for k in range(3) if k != axis]
    lo = min(pos[:, a].min(), pos[:, b].min())
    hi = max(pos[:, a].max(), pos[:, b].max())
    pad = 0.02 * (hi - lo) if hi > lo else 1.0
    return (lo - pad, hi + pad, lo - pad, hi + pad)


def render(pos, mass, h, kind: str, axis: int = 2, at: float = 0.0, npix: int = 400,
           extent: tuple[float, float, float, float] | None = None, dim: int = 3,
           values: np.ndarray | None = None):
    """(image, extent) of 'column', 'slice' or 'map2d' looking along ``axis``;
    with ``values``, their mass-weighted mean there (NaN where no particle reaches)."""
    a, b = [k for k in range(3) if k != axis]
    px, py, pz = pos[:, a], pos[:, b], pos[:, axis] - at
    if extent is None:
        extent = default_extent(pos, axis)
    x0, x1, y0, y1 = extent
    dpix = max(x1 - x0, y1 - y0) / npix
    img = np.zeros((int(math.ceil((y1 - y0) / dpix)), int(math.ceil((x1 - x0) / dpix))))
    mode = {"column": 0, "slice": 1, "map2d": 2}[kind]
    norm = kernel_norm(CUBIC, 3 if mode == 1 else 2)
    px, py, pz = (np.ascontiguousarray(c) for c in (px, py, pz))
    _scatter(img, x0, y0, dpix, px, py, pz, mass, h, mode, column_table(), norm)
    if values is not None:
        weighted = np.zeros_like(img)
        _scatter(weighted, x0, y0, dpix, px, py, pz, mass * values, h, mode, column_table(),
                 norm)
        with np.errstate(invalid="ignore", divide="ignore"):
            img = np.where(img > 0.0, weighted / img, np.nan)
    return img, (x0, x0 + img.shape[1] * dpix, y0, y0 + img.shape[0] * dpix)
