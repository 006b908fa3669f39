"""Hydrogen-helium gas: temperature, mean molecular weight and adiabatic
exponent from u (and, once the gas ionises, from rho).

The model of the source thesis chapter, with the heat capacities built from
partition functions instead of a fit to measured data:

- below the crossover T_diss, hydrogen is molecular. Per H2 molecule
  c_v / k = 3/2 (translation) + c_rot + c_vib; c_rot is that of a frozen 3:1
  mixture of ortho-H2 (odd J) and para-H2 (even J), each from its rotational
  partition function with theta_rot = 85.4 K (the ortho:para ratio of the
  high-temperature equilibrium, kept at low T because conversion is slow);
  c_vib is a harmonic oscillator, theta_vib = 6100 K. Helium atoms add 3/2 k.
- at T_diss, 4.48 eV per molecule is absorbed at constant temperature; the
  dissociated fraction rises linearly with the energy supplied, so 1/mu rises
  linearly from X/2 + Y/4 to X + Y/4 (the gas is neutral up to here).
- above T_diss the gas is atomic H and He, 3/2 k per particle, ionising by
  the Saha equation (parsph.physics.ionisation): H+, He+, He++ and their
  electrons, with the ionisation energies in u.

Metals (1 - X - Y) carry mass but add no particles and no heat capacity.
u(T) is integrated from T = 0 (no zero-point energy) and inverted to tables in
cgs (parsph.physics.h2_he_lookup), built once per (X, Y, T_diss) and cached.
The sound speed is c = sqrt(Gamma_1 P / rho), Gamma_1 = (d ln P / d ln rho)
along du = (P / rho^2) drho, the adiabat of SPH's energy equation.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from parsph.errors import SceneError
from parsph.physics.h2_he_lookup import (RHO_MAX, RHO_MIN, T_TOP, H2HeTable, OutOfTableError,
                                         ionised_grid)
from parsph.physics.ionisation import energy_above_atoms, ionised_state, solve_temperature
from parsph.units import EV, K_B, M_H

__all__ = ["H2HeTable", "OutOfTableError", "RHO_MAX", "RHO_MIN", "T_TOP", "h2_he_table",
           "h2_he_state", "internal_energy_h2_he", "pressure_h2_he", "temperature_h2_he"]

THETA_ROT = 85.4        # K, rotational temperature of H2
THETA_VIB = 6100.0      # K, vibrational temperature of H2
E_DISS = 4.48 * EV      # erg, dissociation energy of one H2 molecule
ORTHO_FRACTION = 0.75   # ortho:para = 3:1
T_MIN = 1.0                     # K, first node above T = 0 of the molecular table
NODES_PER_DECADE = 2000         # keeps the linear interpolation error of T(u) below 1e-7
PLATEAU_NODES = 257             # nodes across the dissociation plateau (mu is not linear in u)
_J_MAX = 80                     # rotational levels summed; J(J+1) theta / T_diss >> 50 beyond


def _rotational_moments(T: np.ndarray, parity: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean rotational energy above the species' ground level, and its variance,
    both in units of k T (the variance is c_rot / k)."""
    J = np.arange(parity, _J_MAX, 2, dtype=float)
    e = (J * (J + 1.0) - J[0] * (J[0] + 1.0)) * THETA_ROT       # K, from the ground level
    x = e[None, :] / np.asarray(T, dtype=float)[:, None]
    w = (2.0 * J + 1.0)[None, :] * np.exp(-x)
    z = w.sum(axis=1)
    m1 = (w * x).sum(axis=1) / z
    m2 = (w * x * x).sum(axis=1) / z
    return m1, m2 - m1 * m1


def cv_rot(T: np.ndarray) -> np.ndarray:
    """Rotational c_v / k per H2 molecule of the frozen 3:1 ortho:para mixture."""
    T = np.atleast_1d(np.asarray(T, dtype=float))
    return (ORTHO_FRACTION * _rotational_moments(T, 1)[1]
            + (1.0 - ORTHO_FRACTION) * _rotational_moments(T, 0)[1])


def u_rot(T: np.ndarray) -> np.ndarray:
    """Rotational energy / k per molecule, closed form (used to check the integral)."""
    T = np.atleast_1d(np.asarray(T, dtype=float))
    return T * (ORTHO_FRACTION * _rotational_moments(T, 1)[0]
                + (1.0 - ORTHO_FRACTION) * _rotational_moments(T, 0)[0])


def cv_vib(T: np.ndarray) -> np.ndarray:
    """Harmonic-oscillator c_v / k per molecule: (x/2)^2 / sinh^2(x/2), x = theta_vib / T."""
    h = 0.5 * THETA_VIB / np.atleast_1d(np.asarray(T, dtype=float))
    with np.errstate(over="ignore"):
        return np.where(h < 300.0, (h / np.sinh(np.minimum(h, 300.0))) ** 2, 0.0)


def cv_h2(T: np.ndarray) -> np.ndarray:
    """c_v / k per H2 molecule: translation, rotation, vibration."""
    return 1.5 + cv_rot(T) + cv_vib(T)


def mu_molecular(X: float, Y: float) -> float:
    return 1.0 / (0.5 * X + 0.25 * Y)


def mu_atomic(X: float, Y: float) -> float:
    return 1.0 / (X + 0.25 * Y)


def cv_molecular(T: np.ndarray, X: float, Y: float) -> np.ndarray:
    """c_v in erg / (g K) of the molecular gas (below T_diss)."""
    return K_B / M_H * (0.5 * X * cv_h2(T) + 0.25 * Y * 1.5)


def cv_atomic(X: float, Y: float) -> float:
    """c_v in erg / (g K) of the atomic gas (above T_diss)."""
    return 1.5 * K_B / M_H * (X + 0.25 * Y)


def latent_heat(X: float) -> float:
    """Dissociation energy per gram: X / (2 m_H) molecules per gram, 4.48 eV each."""
    return 0.5 * X / M_H * E_DISS


def u_of_T(T: float, X: float, Y: float, T_diss: float, rho: float | None = None) -> float:
    """u(T) in erg/g by adaptive quadrature of c_v (the reference the tables are tested
    against). At T = T_diss it returns the start of the plateau. Above T_diss the
    gas is atomic: in Saha equilibrium at density ``rho`` (g/cm^3), or, with
    ``rho=None``, neutral (the model without ionisation)."""
    from scipy.integrate import quad

    f = lambda t: float(cv_molecular(np.array([t]), X, Y)[0])  # noqa: E731
    top = min(T, T_diss)
    brk = [b for b in (THETA_ROT, 3 * THETA_ROT, THETA_VIB / 10, THETA_VIB / 3) if b < top]
    u, _ = quad(f, 0.0, top, points=brk or None, epsabs=0.0, epsrel=1e-13, limit=500)
    if T > T_diss:
        u += latent_heat(X) + cv_atomic(X, Y) * (T - T_diss)
        if rho is not None:  # the electrons' heat and the ionisation energy on top
            u += float(ionised_state(rho, T, X, Y)["w"]) - cv_atomic(X, Y) * T
    return u


def _integrate_molecular(T: np.ndarray, X: float, Y: float) -> np.ndarray:
    """u at the nodes T[0] = 0 < T[1] < ...: 8-point Gauss-Legendre on every interval,
    summed; c_v is smooth on each interval, so this is exact to rounding."""
    xg, wg = np.polynomial.legendre.leggauss(8)
    a, b = T[:-1], T[1:]
    t = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * xg[None, :]
    cv = cv_molecular(t.ravel(), X, Y).reshape(t.shape)
    du = 0.5 * (b - a) * (cv * wg[None, :]).sum(axis=1)
    return np.concatenate([[0.0], np.cumsum(du)])




@lru_cache(maxsize=8)
def h2_he_table(X: float, Y: float, T_diss: float) -> H2HeTable:
    """The lookup tables for one composition and crossover, built once per process
    (about a second: the ionised grid has 2e5 nodes)."""
    if not X + Y > 0.0:
        raise SceneError("eos.kind = 'h2_he' needs hydrogen or helium: X + Y > 0")
    e = float(ionised_state(RHO_MIN, T_diss, X, Y)["e"]) / (X + 0.5 * Y)
    if e > 1e-3:  # the gas at and below T_diss is neutral by assumption: keep it true
        raise SceneError(f"eos.T_diss = {T_diss:g} K: Saha equilibrium would already have "
                         f"{e:.2g} of the electrons free there at {RHO_MIN:g} g/cm^3, but the "
                         "model keeps molecular and dissociating gas neutral; use T_diss "
                         "<= 3200 K")
    decades = np.log10(T_diss / T_MIN)
    T_mol = np.concatenate([[0.0], np.logspace(0.0, np.log10(T_diss),
                                               int(decades * NODES_PER_DECADE) + 1)])
    T_mol[-1] = T_diss  # logspace may miss the end by an ulp; the plateau starts exactly here
    u_mol = _integrate_molecular(T_mol, X, Y)
    f = np.linspace(0.0, 1.0, PLATEAU_NODES)                 # dissociated fraction
    u_plat = u_mol[-1] + f * latent_heat(X)
    mu_plat = 1.0 / (0.5 * X * (1.0 + f) + 0.25 * Y)
    r = K_B / M_H
    # Gamma_1 = (rho/P)(dP/drho)_u + (1/rho)(dP/du)_rho; P / rho = r T / mu depends on u
    # alone, so the first term is 1 and the second r d(T/mu)/du: r / (mu c_v) while
    # molecular (T = 0: rotation and vibration frozen, 5/3), r T_diss d(1/mu)/du
    # = k T_diss / E_diss on the plateau
    g_mol = np.concatenate([[5.0 / 3.0], 1.0 + r / (mu_molecular(X, Y)
                                                    * cv_molecular(T_mol[1:], X, Y))])
    g_plat = np.full(f.size, 1.0 + K_B * T_diss / E_DISS)
    grid = ionised_grid(X, Y, T_diss)
    # above the plateau u = u_shift + w, w the energy of the atoms above their T = 0
    u_shift = float(u_plat[-1]) - cv_atomic(X, Y) * T_diss
    arrays = dict(u=np.concatenate([u_mol, u_plat]),
                  T=np.concatenate([T_mol, np.full(f.size, T_diss)]),
                  mu=np.concatenate([np.full(T_mol.size, mu_molecular(X, Y)), mu_plat]),
                  gamma1=np.concatenate([g_mol, g_plat]))
    for a in list(arrays.values()) + [v for v in grid.values() if isinstance(v, np.ndarray)]:
        a.setflags(write=False)
    return H2HeTable(X=X, Y=Y, T_diss=T_diss, u_shift=u_shift, **arrays, **grid)


def h2_he_state(rho: np.ndarray, u: np.ndarray, table: H2HeTable, ids: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(T [K], mu, P/rho [erg/g], Gamma_1) at arrays rho [g/cm^3] and u [erg/g].
    A particle off the tables raises OutOfTableError naming it (by ``ids`` if
    given, else by index), its rho, u and T: nothing is clamped."""
    u = np.asarray(u, dtype=float)
    T, mu, g, bad = table.lookup(rho, u)
    if bad >= 0:
        raise OutOfTableError(_off_table_message(np.broadcast_to(rho, u.shape).ravel()[bad],
                                                 u.ravel()[bad], table, bad, ids))
    shape = u.shape
    return T.reshape(shape), mu.reshape(shape), (K_B / M_H * T / mu).reshape(shape), \
        g.reshape(shape)


def pressure_h2_he(rho: np.ndarray, u: np.ndarray, table: H2HeTable, *, u_to_cgs: float = 1.0,
                   rho_to_cgs: float = 1.0, ids: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """P = rho (k/m_H) T / mu and c = sqrt(Gamma_1 P / rho), in the units of rho and
    u (cgs by default; code units with the two conversion factors to cgs).
    Gamma_1 is the adiabatic exponent of the model, (d ln P / d ln rho) along
    du = (P / rho^2) drho, the path of SPH's energy equation."""
    _, _, prho, g = h2_he_state(np.asarray(rho) * rho_to_cgs, np.asarray(u) * u_to_cgs,
                                table, ids)
    prho = prho / u_to_cgs
    return rho * prho, np.sqrt(g * prho)


def temperature_h2_he(rho: np.ndarray, u: np.ndarray, table: H2HeTable, *,
                      u_to_cgs: float = 1.0, rho_to_cgs: float = 1.0,
                      ids: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(T [K], mu) at rho and u, in cgs or in code units with the conversion factors."""
    T, mu, _, _ = h2_he_state(np.asarray(rho) * rho_to_cgs, np.asarray(u) * u_to_cgs,
                              table, ids)
    return T, mu


def internal_energy_h2_he(rho: np.ndarray, T: np.ndarray, table: H2HeTable, *,
                          u_to_cgs: float = 1.0, rho_to_cgs: float = 1.0) -> np.ndarray:
    """u at (rho, T), the inverse of temperature_h2_he (for models given by T):
    from the molecular nodes up to T_diss (T = T_diss: the start of the plateau,
    whose every u has that T), from the Saha state above."""
    rho_c, T = np.broadcast_arrays(np.asarray(rho, dtype=float) * rho_to_cgs,
                                   np.asarray(T, dtype=float))
    n_mol = int(np.argmax(table.T == table.T_diss)) + 1     # nodes up to the first at T_diss
    u = np.interp(T, table.T[:n_mol], table.u[:n_mol])
    hot = T > table.T_diss
    if hot.any():
        w = np.empty(int(hot.sum()))
        energy_above_atoms(np.ascontiguousarray(rho_c[hot]), np.ascontiguousarray(T[hot]),
                           table.X, table.Y, w)
        u[hot] = table.u_shift + w
    return u / u_to_cgs


def _off_table_message(rho: float, u: float, table: H2HeTable, index: int,
                       ids: np.ndarray | None) -> str:
    who = f"particle ID {int(ids[index])}" if ids is not None else f"particle index {index}"
    T = float("nan")
    w = u - table.u_shift
    if rho > 0.0 and w > 0.0:  # the model holds at any density: solve it for this one
        T = solve_temperature(rho, w, table.X, table.Y, table.T_diss, table.T_diss, 1.0)[0]
    return (f"h2_he EOS: {who} is off the tables: rho = {rho:.4g} g/cm^3, u = {u:.4g} erg/g, "
            f"T = {T:.4g} K. Above the dissociation plateau (u > {table.u[-1]:.4g} erg/g) "
            f"they cover {RHO_MIN:g} <= rho <= {RHO_MAX:g} g/cm^3 and T up to about "
            f"{T_TOP:g} K (Saha ionisation of H and He)")
