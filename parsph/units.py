"""Code units and their cgs values.

A scene without ``[units]`` (or with ``mass = length = "none"``) is
dimensionless: every unit is 1 and no physical constant is defined. A physical
scene names its mass and length units (or gives them in cgs as numbers); the
time unit follows from G = 1 in code units, t = sqrt(L^3 / (G_cgs M)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from parsph.errors import SceneError

if TYPE_CHECKING:
    from unyt import UnitRegistry

# cgs constants: CODATA 2018 (G, k_B and eV exact or recommended), IAU 2012/2015
# nominal values (au exact, R_sun nominal, GM_sun nominal), Julian year.
G_CGS = 6.67430e-8             # cm^3 g^-1 s^-2
K_B = 1.380649e-16             # erg / K
M_H = 1.6735575e-24            # g, mass of a hydrogen atom
EV = 1.602176634e-12           # erg
GM_SUN = 1.3271244e26          # cm^3 s^-2 (IAU 2015 nominal)
MSUN = GM_SUN / G_CGS          # g; defined through GM_sun so that G M_sun is exact
RSUN = 6.957e10                # cm (IAU 2015 nominal)
AU = 1.495978707e13            # cm (IAU 2012, exact)
PC = AU * 648000.0 / math.pi   # cm
YEAR = 3.15576e7               # s (Julian year)
MJUP = 1.2668653e23 / G_CGS    # g (IAU 2015 nominal GM_jup)
MEARTH = 3.986004e20 / G_CGS   # g (IAU 2015 nominal GM_earth)

MASS_UNITS: dict[str, float] = {"g": 1.0, "kg": 1e3, "mearth": MEARTH, "mjup": MJUP,
                                "msun": MSUN}
LENGTH_UNITS: dict[str, float] = {"cm": 1.0, "m": 1e2, "km": 1e5, "rsun": RSUN, "au": AU,
                                  "pc": PC}
DIMENSIONLESS = "none"
#: unyt's symbols of the named units, with parsph's values in cgs
NAMED_IN_CGS = {"AU": AU, "pc": PC, "Rsun": RSUN, "Msun": MSUN, "Mjup": MJUP,
                "Mearth": MEARTH, "yr": YEAR}
_SI_PER_CGS = {**dict.fromkeys(("AU", "pc", "Rsun"), 1e-2),
               **dict.fromkeys(("Msun", "Mjup", "Mearth"), 1e-3), "yr": 1.0}


@dataclass(frozen=True)
class Units:
    length_cm: float = 1.0
    mass_g: float = 1.0
    time_s: float = 1.0
    physical: bool = False

    @classmethod
    def from_cgs(cls, mass_g: float, length_cm: float) -> "Units":
        """Physical units with G = 1: the time unit follows from mass and length."""
        return cls(length_cm=length_cm, mass_g=mass_g,
                   time_s=math.sqrt(length_cm**3 / (G_CGS * mass_g)), physical=True)

    @classmethod
    def from_scene(cls, params) -> "Units":
        """Units of a scene's ``[units]`` table (``None``: dimensionless)."""
        if params is None:
            return cls()
        mass = _unit_value("units.mass", params.mass, MASS_UNITS)
        length = _unit_value("units.length", params.length, LENGTH_UNITS)
        if (mass is None) != (length is None):
            raise SceneError("units.mass and units.length must be given together "
                             "(both 'none' for dimensionless code units)")
        if mass is None:
            return cls()
        bad = _unrepresentable(mass, length)
        if bad:
            raise SceneError(f"units.mass = {params.mass!r} and units.length = "
                             f"{params.length!r}: {bad} in double precision; every derived "
                             "unit must be a finite, nonzero number in cgs (choose units "
                             "nearer the scene's own scales)")
        return cls.from_cgs(mass, length)

    @property
    def velocity_cm_s(self) -> float:
        return self.length_cm / self.time_s

    @property
    def energy_per_mass_cgs(self) -> float:
        """erg / g of one code unit of specific internal energy (velocity^2)."""
        return self.velocity_cm_s**2

    @property
    def gas_constant(self) -> float:
        """k_B / m_H in code units of specific energy per kelvin."""
        self._require_physical("k_B / m_H")
        return K_B / M_H / self.energy_per_mass_cgs

    @property
    def G(self) -> float:
        """Newton's constant in code units: 1 for physical units, by construction."""
        return G_CGS * self.mass_g * self.time_s**2 / self.length_cm**3 if self.physical else 1.0

    def _require_physical(self, what: str) -> None:
        if not self.physical:
            raise SceneError(f"{what} needs physical units: set [units] mass and length")

    def cgs_factor(self, dims: tuple[int, int, int]) -> float:
        """What turns a code quantity of (length, mass, time) exponents into cgs
        (1 for dimensionless code units)."""
        L, M, T = dims
        return self.length_cm**L * self.mass_g**M * self.time_s**T

    def unit_registry(self) -> "UnitRegistry":
        """A unyt registry with ``code_length``, ``code_mass`` and ``code_time``: these
        units in cgs for a physical scene, dimensionless (1) for a dimensionless one."""
        from unyt import UnitRegistry, dimensions

        reg = UnitRegistry()
        # unyt keeps base values in SI: metres, kilograms, seconds
        for name, value, dim in (("code_length", self.length_cm * 1e-2, dimensions.length),
                                 ("code_mass", self.mass_g * 1e-3, dimensions.mass),
                                 ("code_time", self.time_s, dimensions.time)):
            if self.physical:
                reg.add(name, value, dim)
            else:
                reg.add(name, 1.0, dimensions.dimensionless)
        # unyt's own au, Msun, ... differ from parsph's (IAU nominal) by up to 3e-6:
        # in this registry the names mean what they mean in a scene's [units]
        for symbol, cgs in NAMED_IN_CGS.items():
            reg.modify(symbol, cgs * _SI_PER_CGS[symbol])
        return reg

    def gadget_attributes(self) -> dict[str, float]:
        return {
            "UnitLength_in_cm": self.length_cm,
            "UnitMass_in_g": self.mass_g,
            "UnitVelocity_in_cm_per_s": self.velocity_cm_s,
            "UnitTime_in_s": self.time_s,
            "UnitEnergy_in_cgs": self.mass_g * self.velocity_cm_s**2,
        }


def code_unit(dims: tuple[int, int, int]) -> str:
    """The unyt expression of (length, mass, time) exponents in code units,
    e.g. ``code_mass*code_length**-3`` ("dimensionless" for none)."""
    parts = [f"{name}**{e}" if e != 1 else name
             for name, e in zip(("code_length", "code_mass", "code_time"), dims) if e != 0]
    return "*".join(parts) or "dimensionless"


#: derived units as (length, mass, time) exponents: snapshots write each as a cgs factor
#: and the physics divides by them, so each must be a finite, nonzero double
DERIVED: dict[str, tuple[int, int, int]] = {
    "time": (0, 0, 1), "velocity": (1, 0, -1), "acceleration": (1, 0, -2),
    "specific energy": (2, 0, -2), "specific energy rate": (2, 0, -3), "energy": (2, 1, -2),
    "density": (-3, 1, 0), "column density": (-2, 1, 0), "pressure": (-1, 1, -2)}


def _unrepresentable(mass_g: float, length_cm: float) -> str:
    """Which derived unit of this mass and length is 0 or beyond a double ("" if none),
    each computed the ways the code computes it."""
    try:
        u = Units.from_cgs(mass_g, length_cm)
    except (OverflowError, ZeroDivisionError):  # L^3 or G M beyond a double
        return "the time unit sqrt(L^3 / (G M)) overflows"
    ways = [(f"the {name} unit", lambda d=dims: u.cgs_factor(d)) for name, dims in DERIVED.items()]
    ways += [("the velocity unit", lambda: u.velocity_cm_s),
             ("the specific energy unit", lambda: u.energy_per_mass_cgs),
             ("the density unit", lambda: u.mass_g / u.length_cm**3),
             ("G in code units", lambda: u.G), ("k_B / m_H in code units", lambda: u.gas_constant)]
    ways += [(f"the snapshot's {name}", lambda v=v: v) for name, v in _gadget_or_none(u).items()]
    for what, way in ways:
        try:
            value = way()
        except (OverflowError, ZeroDivisionError):  # a power or a quotient beyond a double
            return f"{what} overflows"
        if value == 0.0:
            return f"{what} is 0"
        if not math.isfinite(value):
            return f"{what} overflows"
    return ""


def _gadget_or_none(u: Units) -> dict[str, float]:
    """The snapshot header's unit attributes, or one overflowing entry if they overflow."""
    try:
        return u.gadget_attributes()
    except (OverflowError, ZeroDivisionError):
        return {"UnitEnergy_in_cgs": math.inf}


def _unit_value(key: str, value: str | float, names: dict[str, float]) -> float | None:
    """cgs value of a unit given by name or as a positive number; None if dimensionless."""
    if isinstance(value, str):
        name = value.strip().lower()
        if name == DIMENSIONLESS:
            return None
        if name not in names:
            raise SceneError(f"{key} = {value!r}: unknown unit; allowed {DIMENSIONLESS!r}, "
                             + ", ".join(repr(n) for n in names) + ", or a number in cgs")
        return names[name]
    if not (math.isfinite(value) and value > 0.0):
        raise SceneError(f"{key} = {value!r}: a unit in cgs must be a positive finite number")
    return float(value)
