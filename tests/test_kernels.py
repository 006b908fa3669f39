"""Kernel identities: normalisation, gradients, the Gaussian truncation."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from parsph.kernels import (CUBIC, GAUSS_CUT, GAUSSIAN, SUPPORT, gaussian_h_factor, kernel_dw,
                            kernel_norm, kernel_w)

SHELL = {1: lambda r: 2.0, 2: lambda r: 2 * math.pi * r, 3: lambda r: 4 * math.pi * r * r}


@pytest.mark.parametrize("kernel", [CUBIC, GAUSSIAN])
@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("h", [0.3, 1.0, 2.5])
def test_normalisation(kernel, dim, h):
    norm = kernel_norm(kernel, dim)
    edges = [0.0, h, 2 * h] if kernel == CUBIC else [0.0, h, 2 * h, GAUSS_CUT * h]
    total = sum(quad(lambda r: kernel_w(r, h, dim, norm, kernel) * SHELL[dim](r), a, b,
                     epsabs=1e-13, epsrel=1e-12)[0] for a, b in zip(edges[:-1], edges[1:]))
    assert abs(total - 1.0) < 1e-6


@pytest.mark.parametrize("kernel", [CUBIC, GAUSSIAN])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_gradient_matches_finite_difference(kernel, dim):
    norm, h, eps = kernel_norm(kernel, dim), 0.7, 1e-6
    for r in np.linspace(0.01, SUPPORT[kernel] * h - 0.01, 57):
        fd = (kernel_w(r + eps, h, dim, norm, kernel) - kernel_w(r - eps, h, dim, norm, kernel)) / (2 * eps)
        assert abs(kernel_dw(r, h, dim, norm, kernel) - fd) < 1e-6 * max(1.0, abs(fd))


@pytest.mark.parametrize("kernel", [CUBIC, GAUSSIAN])
def test_compact_support(kernel):
    norm = kernel_norm(kernel, 3)
    edge = SUPPORT[kernel]
    assert kernel_w(edge * 1.0000001, 1.0, 3, norm, kernel) == 0.0
    assert kernel_dw(edge * 1.0000001, 1.0, 3, norm, kernel) == 0.0
    assert kernel_w(0.0, 1.0, 3, norm, kernel) > 0.0


def test_gaussian_truncation_renormalised():
    # the truncated kernel's constant exceeds the untruncated 1/pi^(3/2) by 1/P(3/2, 9)
    full = 1.0 / math.pi**1.5
    lost = 1.0 - (math.erf(3.0) - 6.0 / math.sqrt(math.pi) * math.exp(-9.0))
    assert kernel_norm(GAUSSIAN, 3) == pytest.approx(full / (1.0 - lost), rel=1e-12)
    assert kernel_norm(GAUSSIAN, 3) > full


def test_gaussian_equated_at_origin():
    # thesis: equating the kernels at the origin gives h_gauss = h_spline * pi^(-1/6) in 3D
    assert gaussian_h_factor(3) == pytest.approx(math.pi ** (-1.0 / 6.0), rel=1e-14)
    for dim in (1, 2, 3):
        f = gaussian_h_factor(dim)
        w_s = kernel_w(0.0, 1.0, dim, kernel_norm(CUBIC, dim), CUBIC)
        w_g = 1.0 / (math.pi ** (dim / 2) * f**dim)
        assert w_g == pytest.approx(w_s, rel=1e-12)


def test_cubic_spline_values():
    # M4 at q = 0, 1, 2 in 3D: sigma = 1/pi
    norm = kernel_norm(CUBIC, 3)
    assert kernel_w(0.0, 1.0, 3, norm, CUBIC) == pytest.approx(1.0 / math.pi)
    assert kernel_w(1.0, 1.0, 3, norm, CUBIC) == pytest.approx(0.25 / math.pi)
    assert kernel_w(2.0, 1.0, 3, norm, CUBIC) == 0.0
