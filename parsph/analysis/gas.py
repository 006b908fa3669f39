"""The thermodynamic state of a snapshot's gas through its scene's EOS: the
temperature and the fraction of hydrogen still molecular, per particle.

Only ``eos.kind = "h2_he"`` knows both (a scene in physical units): T and mu
come from the EOS tables at each particle's Density and InternalEnergy. The
molecular fraction follows from mu: with a fraction f of the H2 dissociated,
1/mu = (X/2)(1 + f) + Y/4 (docs/physics.md), so f_H2 = 1 - f is 1 below the
plateau and falls to 0 across it; above it ionisation only raises 1/mu, and
the clip keeps f_H2 at 0 there.
"""
from __future__ import annotations

import numpy as np

from parsph.errors import ParsphError


def gas_state(rho: np.ndarray, u: np.ndarray, scene_source: dict,
              ids: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """{"temperature": T [K], "mu": mu, "molecular": f_H2} of particles with
    code-unit ``rho`` and ``u``, for the scene given by its parsed TOML source."""
    from parsph.physics.h2_he import h2_he_table, temperature_h2_he
    from parsph.scene.build import build_scene
    from parsph.units import Units

    scene = build_scene(scene_source)
    kind = scene.eos.kind if scene.eos is not None else "none"
    if kind != "h2_he":
        raise ParsphError(f"the gas temperature and molecular fraction need eos.kind = "
                          f"'h2_he'; this snapshot's scene has '{kind}'")
    units = Units.from_scene(scene.units)
    p = scene.eos
    table = h2_he_table(p.X, p.Y, p.T_diss)
    T, mu = temperature_h2_he(rho, u, table, u_to_cgs=units.energy_per_mass_cgs,
                              rho_to_cgs=units.mass_g / units.length_cm**3, ids=ids)
    half_x = 0.5 * p.X
    molecular = np.ones_like(T) if half_x == 0.0 else \
        np.clip(1.0 - (1.0 / mu - half_x - 0.25 * p.Y) / half_x, 0.0, 1.0)
    return {"temperature": T, "mu": mu, "molecular": molecular}
