"""Time-step criteria that do not belong to one effect: force and cooling.

    dt_force  = C_f min_i sqrt(h_i / |a_i|)
    dt_energy = C_u min_i u_i / |du_i/dt|   over cooling particles (du < 0)

The effects add their own (hydro: Courant with the viscous signal speed).
"""
from __future__ import annotations

import numpy as np


def force_dt(h: np.ndarray, acc: np.ndarray, factor: float) -> float:
    a = np.sqrt(np.einsum("ij,ij->i", acc, acc))
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(a > 0, np.sqrt(h / a), np.inf)
    return factor * float(dt.min(initial=np.inf))


def cooling_dt(u: np.ndarray, du: np.ndarray, factor: float) -> float:
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(du < 0, u / -du, np.inf)
    return factor * float(dt.min(initial=np.inf))
