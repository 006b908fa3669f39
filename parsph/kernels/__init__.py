"""Smoothing kernels W(r, h) and dW/dr in 1, 2 and 3 dimensions.

Two kernels, chosen by an integer code so that one compiled loop serves both:

* ``CUBIC`` (0): the M4 cubic spline of Monaghan & Lattanzio (1985), support 2h.
* ``GAUSSIAN`` (1): exp(-q^2) / (pi^(d/2) h^d), truncated at q = 3 and
  renormalised so that the truncated kernel integrates to exactly one.

All functions are pure ``@njit`` scalars; the normalisation constants are
computed once at import time and passed in (``norm``) so the kernels hold no
globals that change.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

CUBIC = 0
GAUSSIAN = 1
KERNEL_CODES = {"cubic": CUBIC, "gaussian": GAUSSIAN}

#: support radius in units of h
SUPPORT = {CUBIC: 2.0, GAUSSIAN: 3.0}
GAUSS_CUT = 3.0


def kernel_norm(kernel: int, dim: int) -> float:
    """Normalisation sigma_d such that W = sigma_d w(q) / h^d integrates to 1."""
    if kernel == CUBIC:
        return {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}[dim]
    if kernel == GAUSSIAN:
        from scipy.special import gammainc  # here: scipy.special takes 0.2 s to load

        # fraction of the full Gaussian's mass inside q < 3 is P(d/2, 9)
        return 1.0 / (math.pi ** (dim / 2.0) * gammainc(dim / 2.0, GAUSS_CUT**2))
    raise ValueError(f"unknown kernel code {kernel}")


def gaussian_h_factor(dim: int) -> float:
    """h_gauss / h_spline from equating both kernels at the origin (thesis eq. 2.4-2.5).

    In 3D this is pi^(-1/6)."""
    return (1.0 / (math.pi ** (dim / 2.0) * kernel_norm(CUBIC, dim))) ** (1.0 / dim)


@njit(cache=True, inline="always")
def w_shape(q: float, kernel: int) -> float:
    """Dimensionless kernel shape w(q) (without sigma_d)."""
    if kernel == CUBIC:
        if q < 1.0:
            return 1.0 - 1.5 * q * q + 0.75 * q * q * q
        if q < 2.0:
            t = 2.0 - q
            return 0.25 * t * t * t
        return 0.0
    if q < GAUSS_CUT:
        return math.exp(-q * q)
    return 0.0


@njit(cache=True, inline="always")
def dw_shape(q: float, kernel: int) -> float:
    """dw/dq of the dimensionless shape."""
    if kernel == CUBIC:
        if q < 1.0:
            return -3.0 * q + 2.25 * q * q
        if q < 2.0:
            t = 2.0 - q
            return -0.75 * t * t
        return 0.0
    if q < GAUSS_CUT:
        return -2.0 * q * math.exp(-q * q)
    return 0.0


@njit(cache=True, inline="always")
def cubic_shapes(q: float) -> tuple[float, float]:
    """(w(q), dw/dq) of the M4 spline with both pieces computed and one selected: the
    bits of :func:`w_shape` and :func:`dw_shape`, without branches, so that loops over
    neighbours run in vector lanes."""
    t = 2.0 - q
    w = 1.0 - 1.5 * q * q + 0.75 * q * q * q if q < 1.0 else (0.25 * t * t * t if q < 2.0 else 0.0)
    dw = -3.0 * q + 2.25 * q * q if q < 1.0 else (-0.75 * t * t if q < 2.0 else 0.0)
    return w, dw


@njit(cache=True, inline="always")
def _hinv_pow(h: float, dim: int) -> tuple[float, float]:
    """(1/h, 1/h^dim)."""
    hinv = 1.0 / h
    return hinv, hinv if dim == 1 else (hinv * hinv if dim == 2 else hinv * hinv * hinv)


@njit(cache=True, inline="always")
def kernel_w(r: float, h: float, dim: int, norm: float, kernel: int) -> float:
    """W(r, h)."""
    hinv, hd = _hinv_pow(h, dim)
    return norm * hd * w_shape(r * hinv, kernel)


@njit(cache=True, inline="always")
def kernel_dw(r: float, h: float, dim: int, norm: float, kernel: int) -> float:
    """dW/dr at (r, h)."""
    hinv, hd = _hinv_pow(h, dim)
    return norm * hd * hinv * dw_shape(r * hinv, kernel)


@njit(cache=True, inline="always")
def cubic_w_dwdh(r: float, h: float, dim: int, norm: float) -> tuple[float, float]:
    """(W, dW/dh) of the M4 spline at (r, h), branch-free: the bits of
    :func:`kernel_w` and :func:`kernel_dwdh` for ``CUBIC``."""
    hinv, hd = _hinv_pow(h, dim)
    q = r * hinv
    w, dw = cubic_shapes(q)
    return norm * hd * w, -norm * hd * hinv * (dim * w + q * dw)


@njit(cache=True, inline="always")
def kernel_dwdh(r: float, h: float, dim: int, norm: float, kernel: int) -> float:
    """dW/dh at (r, h): W = sigma h^-d w(r/h) gives -sigma h^-(d+1) (d w + q dw/dq)."""
    hinv, hd = _hinv_pow(h, dim)
    q = r * hinv
    return -norm * hd * hinv * (dim * w_shape(q, kernel) + q * dw_shape(q, kernel))


@njit(cache=True)
def kernel_w_array(r: np.ndarray, h: float, dim: int, norm: float, kernel: int) -> np.ndarray:
    """Vectorised W for tests and plots."""
    out = np.empty(r.size)
    for i in range(r.size):
        out[i] = kernel_w(r[i], h, dim, norm, kernel)
    return out
