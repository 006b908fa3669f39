"""Time-step criteria that do not belong to one effect, per particle: force and cooling.

    dt_force,i  = C_f sqrt(h_i / |a_i|)
    dt_energy,i = C_u u_i / |du_i/dt|   for cooling particles (du < 0), else inf

The effects add their own (hydro: Courant with the viscous signal speed).
"""
from __future__ import annotations

import numpy as np


def force_dts(h: np.ndarray, acc: np.ndarray, factor: float) -> np.ndarray:
    a = np.sqrt(np.einsum("ij,ij->i", acc, acc))
    with np.errstate(divide="ignore", invalid="ignore"):
        return factor * np.where(a > 0, np.sqrt(h / a), np.inf)


def cooling_dts(u: np.ndarray, du: np.ndarray, factor: float) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return factor * np.where(du < 0, u / -du, np.inf)
