"""The frozen :class:`Scene`: one validated scene, and what follows from its tables."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from parsph.scene.tables import (CheckpointParams, ConductivityParams, DomainParams, EosParams,
                                 GravityParams, HydroParams, IntegratorParams, RadiationParams,
                                 RunParams, UnitsParams, ViscosityParams)


@dataclass(frozen=True)
class Scene:
    run: RunParams
    domain: DomainParams
    initial_kind: str
    initial: Any  # the generator's parameter dataclass
    integrator: IntegratorParams
    checkpoint: CheckpointParams = CheckpointParams()
    units: UnitsParams | None = None
    hydro: HydroParams | None = None
    eos: EosParams | None = None
    viscosity: ViscosityParams | None = None
    conductivity: ConductivityParams | None = None
    gravity: GravityParams | None = None
    radiation: RadiationParams | None = None
    extra: dict = dataclasses.field(default_factory=dict)  # tables of registered effects
    source: dict = dataclasses.field(default_factory=dict, compare=False)

    @property
    def n_neigh(self) -> int:
        if self.hydro is not None:
            return self.hydro.n_neigh or {1: 5, 2: 20, 3: 50}[self.domain.dim]
        if self.needs_h:
            return self.gravity.n_neigh
        return 0

    @property
    def leaf_size(self) -> int:
        """Particles per tree leaf: [hydro]'s, else [gravity]'s (a walk of gravity alone
        visits fewer, fuller leaves: a Plummer sphere's leaves of at most 8 held 3 on
        average)."""
        if self.hydro is not None:
            return self.hydro.leaf_size
        return self.gravity.leaf_size if self.gravity is not None else 8

    @property
    def needs_h(self) -> bool:
        """Smoothing lengths are computed: for hydro, or for kernel-softened gravity."""
        g = self.gravity
        return self.hydro is not None or (g is not None and g.softening == "kernel"
                                          and g.h_grav in ("hydro", "gradh"))

    @property
    def gradh(self) -> bool:
        """h solved with the density (grad-h SPH, or grad-h softening without hydro)."""
        if self.hydro is not None:
            return self.hydro.formulation == "gradh"
        g = self.gravity
        return g is not None and g.softening == "kernel" and g.h_grav == "gradh"

    @property
    def gradh_softening(self) -> bool:
        """Grad-h SPH's softening term zeta: gravity softened by the kernel of the h
        that grad-h solves with the density."""
        g = self.gravity
        return self.gradh and g is not None and g.softening == "kernel" and \
            g.h_grav != "constant"

    @property
    def energy_equation(self) -> bool:
        return self.eos is not None and self.eos.kind in ("ideal", "h2_he")
