"""Measures of a two-body encounter from its snapshots (particle IDs below
n_1 are body 1, the rest body 2; see :mod:`parsph.ics.encounter`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from parsph.io.snapshot import read_snapshot

TRACK_COLUMNS = ("t", "separation", "spin_2", "spin_1", "outside_2")


def body_centre(pos: np.ndarray, vel: np.ndarray, mass: np.ndarray,
                rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity of a body's core: the centre of mass of its densest
    half, which stripped gas does not drag."""
    core = rho >= np.median(rho)
    m = mass[core]
    return (m[:, None] * pos[core]).sum(0) / m.sum(), (m[:, None] * vel[core]).sum(0) / m.sum()


def body_state(d: dict, sel: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, float,
                                                                   float]:
    """Core position, core velocity, spin L_z about the core and the mass
    fraction farther than 2 radii from the core, of the particles ``sel``."""
    x, v, m = d["Coordinates"][sel], d["Velocities"][sel], d["Masses"][sel]
    c, vc = body_centre(x, v, m, d["Density"][sel])
    spin = float(np.sum(m * np.cross(x - c, v - vc)[:, 2]))
    outside = float(m[np.linalg.norm(x - c, axis=1) > 2.0 * radius].sum() / m.sum())
    return c, vc, spin, outside


def encounter_track(snapshots: list[str | Path], n_1: int, radius_1: float,
                    radius_2: float) -> np.ndarray:
    """One row per snapshot: time, core separation, spins L_z of body 2 and
    body 1, and body 2's mass fraction beyond twice its radius (stripped or
    stretched gas)."""
    rows = []
    for path in snapshots:
        d = read_snapshot(path)
        one = d["ParticleIDs"] < n_1
        c1, _, s1, _ = body_state(d, one, radius_1)
        c2, _, s2, out2 = body_state(d, ~one, radius_2)
        rows.append((d["Time"], float(np.linalg.norm(c2 - c1)), s2, s1, out2))
    return np.array(rows, dtype=[(c, float) for c in TRACK_COLUMNS])
