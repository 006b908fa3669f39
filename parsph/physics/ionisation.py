"""Atomic hydrogen-helium gas in Saha equilibrium: H -> H+, He -> He+ -> He++.

Per hydrogen mass m_H the gas holds X hydrogen and Y/4 helium nuclei and
e = X x + (Y/4)(y1 + 2 y2) free electrons, x = n(H+)/n_H, y_k = n(He^k+)/n_He.
Each ionisation obeys

    n_{i+1} n_e / n_i = (2 g_{i+1} / g_i) (2 pi m_e k T / h^2)^(3/2) exp(-chi_i / kT)

with ground-state weights only (H: 2 -> 1, He: 1 -> 2 -> 1) and n_e = rho e / m_H.
The particles per m_H are N = 1/mu = X + Y/4 + e, P / rho = (k/m_H) N T, and the
energy above that of the neutral atoms at T = 0 is

    w = (3/2) (k/m_H) N T + (X x chi_H + (Y/4)(y1 chi_He1 + y2 (chi_He1 + chi_He2))) / m_H.

For a given (rho, T) the Saha system collapses to one equation for ln e
(monotone: the root is unique), solved by a safeguarded Newton iteration.
The derivatives of e follow from differentiating it implicitly, and with them
the adiabatic exponent of the energy equation du = (P / rho^2) drho:

    Gamma_1 = (d ln P / d ln rho)_u + (1/rho)(dP/du)_rho
            = chi_rho + chi_T (P/rho - (dw/d ln rho)_T) / (dw/d ln T)_rho

(chi_rho, chi_T: the logarithmic derivatives of P at constant T and rho).
Scalar @njit kernels, so that a table is built node by node with warm starts.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from parsph.units import EV, K_B, M_H

CHI_H = 13.598434 * EV        # erg, ionisation energies (NIST ASD)
CHI_HE1 = 24.587389 * EV
CHI_HE2 = 54.417765 * EV
M_E = 9.1093837015e-28        # g (CODATA 2018)
H_PLANCK = 6.62607015e-27     # erg s (exact)
#: ln of (2 pi m_e k / h^2)^(3/2), cm^-3 K^-3/2
LN_SAHA = 1.5 * math.log(2.0 * math.pi * M_E * K_B / H_PLANCK**2)


@njit(cache=True, inline="always")
def _logistic(s):
    """(x, 1 - x) of x = S / (1 + S) given ln S, without overflow either side."""
    if s > 0.0:
        q = math.exp(-s)
        return 1.0 / (1.0 + q), q / (1.0 + q)
    q = math.exp(s)
    return q / (1.0 + q), 1.0 / (1.0 + q)


@njit(cache=True)
def _fractions(lk_h, lk_1, lk_2, z):
    """x, 1 - x, y0, y1, y2 for ln e = z, given ln K_i = ln (n_{i+1} n_e / n_i) at
    n_e = rho / m_H (that is, at e = 1)."""
    x, xn = _logistic(lk_h - z)
    l1 = lk_1 - z
    l2 = l1 + lk_2 - z
    m = max(0.0, l1, l2)
    a0, a1, a2 = math.exp(-m), math.exp(l1 - m), math.exp(l2 - m)
    s = a0 + a1 + a2
    return x, xn, a0 / s, a1 / s, a2 / s


@njit(cache=True)
def solve_electrons(rho, T, X, Y, z):
    """ln e of Saha equilibrium at (rho, T), from the start z; returns
    (ln e, ln K_H, ln K_He1, ln K_He2)."""
    lk = LN_SAHA + 1.5 * math.log(T) - math.log(rho / M_H)
    kt = K_B * T
    lk_h = lk - CHI_H / kt
    lk_1 = lk + math.log(4.0) - CHI_HE1 / kt
    lk_2 = lk - CHI_HE2 / kt
    hi = math.log(X + 0.5 * Y)          # every atom fully ionised: g(hi) >= 0
    lo = -745.0                          # n_e -> 0: fully ionised again, g(lo) < 0
    if not lo < z < hi:
        z = 0.5 * (min(lk_h, 0.0) + math.log(max(X, 1e-300)))  # neutral-limit guess
        z = min(max(z, lo + 1.0), hi)
    step = hi - lo
    for _it in range(200):
        x, xn, y0, y1, y2 = _fractions(lk_h, lk_1, lk_2, z)
        e = max(X * x + 0.25 * Y * (y1 + 2.0 * y2), 1e-300)
        b = X * x * xn + 0.25 * Y * (y0 * (y1 + 2.0 * y2) + y2 * (2.0 * y0 + y1))
        g = z - math.log(e)
        if g > 0.0:
            hi = z
        else:
            lo = z
        zn = z - g / (1.0 + b / e)
        if not lo <= zn <= hi or abs(zn - z) > 0.5 * step:
            zn = 0.5 * (lo + hi)
        step = abs(zn - z)
        z = zn
        if step < 1e-14 * max(1.0, abs(z)):
            break
    return z, lk_h, lk_1, lk_2


@njit(cache=True, inline="always")
def _energy_rate(s_h, s_1, s_2, x, xn, y0, y1, y2, X, Y):
    """d(ionisation energy per gram) for the changes s_i of ln K_i - ln e."""
    dx = x * xn * s_h
    dy1 = y1 * (y0 * s_1 - y2 * s_2)
    dy2 = y2 * (y0 * s_1 + (1.0 - y2) * s_2)
    return (X * CHI_H * dx + 0.25 * Y * (CHI_HE1 * dy1 + (CHI_HE1 + CHI_HE2) * dy2)) / M_H


@njit(cache=True)
def thermo(rho, T, X, Y, z0):
    """The state at (rho, T) (cgs) from the start z0 for ln e. Returns
    (ln e, N, w, P/rho, Gamma_1, dw/dlnT, dw/dlnrho, chi_T, chi_rho, x, y1, y2)."""
    z, lk_h, lk_1, lk_2 = solve_electrons(rho, T, X, Y, z0)
    x, xn, y0, y1, y2 = _fractions(lk_h, lk_1, lk_2, z)
    e = math.exp(z)
    kt = K_B * T
    a_h, a_1, a_2 = 1.5 + CHI_H / kt, 1.5 + CHI_HE1 / kt, 1.5 + CHI_HE2 / kt
    b_h = X * x * xn
    b_1 = 0.25 * Y * y0 * (y1 + 2.0 * y2)
    b_2 = 0.25 * Y * y2 * (2.0 * y0 + y1)
    b = b_h + b_1 + b_2
    # implicit derivatives of ln e: (e + B) dln e = (sum B_i a_i) dln T - B dln rho
    de_t = (b_h * a_h + b_1 * a_1 + b_2 * a_2) / (e + b)
    de_r = -b / (e + b)
    d_t = _energy_rate(a_h - de_t, a_1 - de_t, a_2 - de_t, x, xn, y0, y1, y2, X, Y)
    d_r = _energy_rate(-1.0 - de_r, -1.0 - de_r, -1.0 - de_r, x, xn, y0, y1, y2, X, Y)
    r = K_B / M_H
    n = X + 0.25 * Y + e
    prho = r * n * T
    w = 1.5 * prho + (X * x * CHI_H + 0.25 * Y * (y1 * CHI_HE1 + y2 * (CHI_HE1 + CHI_HE2))) / M_H
    w_t = 1.5 * r * T * (n + e * de_t) + d_t
    w_r = 1.5 * r * T * e * de_r + d_r
    chi_t = 1.0 + e * de_t / n
    chi_r = 1.0 + e * de_r / n
    gamma1 = chi_r + chi_t * (prho - w_r) / w_t
    return z, n, w, prho, gamma1, w_t, w_r, chi_t, chi_r, x, y1, y2


@njit(cache=True)
def solve_temperature(rho, w, X, Y, T_floor, T, z):
    """(T, state of ``thermo``) at which the energy above the neutral atoms is w,
    from the start (T, z); T >= T_floor (where the atomic gas begins).
    Safeguarded Newton in ln T: w rises with T at fixed rho."""
    lo = math.log(T_floor)
    hi = math.log(max(w / (1.5 * K_B / M_H * (X + 0.25 * Y)), T_floor))  # neutral: hottest
    lt = min(max(math.log(T), lo), hi)
    step = hi - lo
    for _it in range(200):
        s = thermo(rho, math.exp(lt), X, Y, z)
        z = s[0]
        f = s[2] - w
        if f > 0.0:
            hi = lt
        else:
            lo = lt  # (w already reached at T_floor: the bracket closes there)
        ln = lt - f / s[5]
        # bisect when Newton leaves the bracket or converges slower than bisection
        # (it can cycle across an ionisation front, where w bends sharply)
        if not lo <= ln <= hi or abs(ln - lt) > 0.5 * step:
            ln = 0.5 * (lo + hi)
        step = abs(ln - lt)
        if step < 1e-13 or hi - lo < 1e-13:
            break  # ln T to 1e-13 or better: Newton's next step is of order step^2
        lt = ln
    return math.exp(lt), s


@njit(cache=True)
def fill_table(ln_rho, ln_w, X, Y, T_floor, ln_T, ln_N, gamma1, s_T, s_N):
    """ln T, ln N and Gamma_1 at every (rho, w) node, and the slopes d ln T / d ln w
    and d ln N / d ln w at constant rho (for Hermite interpolation in ln w), along
    w at each rho with the previous node's solution as the start of the next."""
    for i in range(ln_rho.size):
        rho = math.exp(ln_rho[i])
        T, z = T_floor, 1.0
        for j in range(ln_w.size):
            w = math.exp(ln_w[j])
            T, s = solve_temperature(rho, w, X, Y, T_floor, T, z)
            z = s[0]
            ln_T[i, j] = math.log(T)
            ln_N[i, j] = math.log(s[1])
            gamma1[i, j] = s[4]
            s_T[i, j] = w / s[5]                     # (d ln T / d ln w)_rho = w / (dw/dln T)
            s_N[i, j] = (s[7] - 1.0) * s_T[i, j]     # d ln N / d ln T = chi_T - 1


@njit(cache=True)
def energy_above_atoms(rho, T, X, Y, out):
    """w at every (rho[i], T[i]); each from the same start, so that a value does not
    depend on its neighbours in the array."""
    for i in range(rho.size):
        out[i] = thermo(rho[i], T[i], X, Y, 1.0)[2]


def ionised_state(rho, T, X: float, Y: float) -> dict[str, np.ndarray]:
    """The Saha state at arrays (rho, T) in cgs: keys e, N, w, prho, gamma1, w_T,
    w_rho, chi_T, chi_rho, x, y1, y2 (w_T = dw/dln T at rho, w_rho = dw/dln rho at T)."""
    rho, T = np.broadcast_arrays(np.asarray(rho, dtype=float), np.asarray(T, dtype=float))
    keys = ("e", "N", "w", "prho", "gamma1", "w_T", "w_rho", "chi_T", "chi_rho", "x", "y1", "y2")
    out = {k: np.empty(rho.shape) for k in keys}
    for idx in np.ndindex(rho.shape):
        s = thermo(float(rho[idx]), float(T[idx]), X, Y, 1.0)
        for k, v in zip(keys, (math.exp(s[0]),) + s[1:]):
            out[k][idx] = v
    return out


def full_ionisation(X: float, Y: float) -> tuple[float, float]:
    """(N, ionisation energy per gram) of the fully ionised gas: N = 2X + 3Y/4."""
    return 2.0 * X + 0.75 * Y, (X * CHI_H + 0.25 * Y * (CHI_HE1 + CHI_HE2)) / M_H
