"""Code units and their cgs values. Dimensionless scenes use 1 for each."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Units:
    length_cm: float = 1.0
    mass_g: float = 1.0
    time_s: float = 1.0

    @property
    def velocity_cm_s(self) -> float:
        return self.length_cm / self.time_s

    def gadget_attributes(self) -> dict[str, float]:
        return {
            "UnitLength_in_cm": self.length_cm,
            "UnitMass_in_g": self.mass_g,
            "UnitVelocity_in_cm_per_s": self.velocity_cm_s,
            "UnitTime_in_s": self.time_s,
            "UnitEnergy_in_cgs": self.mass_g * self.velocity_cm_s**2,
        }
