"""Scenes: TOML files loaded into frozen, validated dataclasses.

Every table is checked against the parameter dataclass of what it switches on
(:mod:`parsph.params`): unknown keys name the nearest valid key, wrong types
and ranges name the key, the value and what is allowed. A table that is absent
is an effect that is off. Validation is deterministic, so every MPI rank
reaches the same verdict without communicating.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import tomllib
import types
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from parsph.errors import SceneError
from parsph.params import allowed_text, field_type, fields_of, param


@dataclass(frozen=True)
class RunParams:
    name: str = param("run", "name of the run, used for the output folder")
    t_end: float = param(1.0, "end time of the run", unit="time", min=0.0, min_exclusive=True)
    max_steps: int = param(0, "stop after this many steps (0: no limit)", min=0)
    output_every: float = param(0.0, "snapshot interval in time (0: only the first and last)",
                                unit="time", min=0.0)
    output_every_steps: int = param(0, "snapshot interval in steps (0: off)", min=0)
    log_every: int = param(10, "print a step line every this many steps (every step goes "
                           "to timing.csv)", min=1)
    snapshots: bool = param(True, "write HDF5 snapshots")
    threads: int = param(1, "numba threads per rank for the neighbour search, density, force "
                         "and gravity loops (the same bits for any number)", min=1)


@dataclass(frozen=True)
class DomainParams:
    dim: int = param(3, "number of spatial dimensions", choices=(1, 2, 3))
    periodic: tuple[bool, bool, bool] = param((False, False, False), "periodic boundary per axis")
    box_lo: tuple[float, float, float] = param((0.0, 0.0, 0.0), "lower corner of the periodic box",
                                               unit="length")
    box_hi: tuple[float, float, float] = param((1.0, 1.0, 1.0), "upper corner of the periodic box",
                                               unit="length")
    rebalance: float = param(1.05, "redraw the rank domains when the max/mean of the measured "
                             "cost per rank would exceed this", min=1.0)


@dataclass(frozen=True)
class HydroParams:
    kernel: str = param("cubic", "smoothing kernel: M4 cubic spline or truncated Gaussian",
                        choices=("cubic", "gaussian"))
    n_neigh: int = param(0, "neighbour number N_N (0: 5, 20, 50 in 1, 2, 3D)", min=0)
    h_method: str = param("exact", "exact k-th-neighbour h, or the iterative update",
                          choices=("exact", "iterative"))
    h_min: float = param(0.0, "floor on the smoothing length", unit="length", min=0.0)
    leaf_size: int = param(8, "particles per tree leaf", min=1)


@dataclass(frozen=True)
class UnitsParams:
    mass: str | float = param("none", "mass unit: a name ('g', 'kg', 'mearth', 'mjup', 'msun'), "
                              "grams as a number, or 'none' (dimensionless)")
    length: str | float = param("none", "length unit: a name ('cm', 'm', 'km', 'rsun', 'au', "
                                "'pc'), centimetres as a number, or 'none' (dimensionless); "
                                "the time unit follows from G = 1")


@dataclass(frozen=True)
class EosParams:
    kind: str = param("ideal", "equation of state",
                      choices=("ideal", "isothermal", "polytropic", "barotropic", "h2_he"))
    gamma: float = param(5.0 / 3.0, "ratio of specific heats (ideal, polytropic)", min=1.0)
    cs: float = param(1.0, "sound speed (isothermal), isothermal sound speed c0 below rho_1 "
                      "(barotropic)", unit="velocity", min=0.0, min_exclusive=True)
    K: float = param(1.0, "polytropic constant of P = K rho^gamma", min=0.0, min_exclusive=True)
    rho_1: float = param(1.0, "barotropic: density where gamma 1 -> 7/5 (Bate 1998: "
                         "1e-13 g/cm^3; the default makes it the density unit)", unit="density",
                         min=0.0, min_exclusive=True)
    rho_2: float = param(5.7e5, "barotropic: density where gamma 7/5 -> 1.1 (Bate 1998 ratio "
                         "rho_2 / rho_1 = 5.7e5)", unit="density", min=0.0, min_exclusive=True)
    rho_3: float = param(1e10, "barotropic: density where gamma 1.1 -> 5/3 (Bate 1998 ratio "
                         "rho_3 / rho_1 = 1e10)", unit="density", min=0.0, min_exclusive=True)
    X: float = param(0.7, "h2_he: hydrogen mass fraction", min=0.0, max=1.0)
    Y: float = param(0.28, "h2_he: helium mass fraction (metals, 1 - X - Y, carry mass only)",
                     min=0.0, max=1.0)
    T_diss: float = param(2000.0, "h2_he: H2 dissociation crossover temperature, where "
                          "4.48 eV per molecule is absorbed", unit="K", min=0.0,
                          min_exclusive=True)


@dataclass(frozen=True)
class ViscosityParams:
    kind: str = param("monaghan_gingold", "artificial viscosity", choices=("monaghan_gingold",))
    alpha: float = param(1.0, "linear viscosity coefficient", min=0.0)
    beta: float = param(2.0, "quadratic viscosity coefficient", min=0.0)
    eta2: float = param(0.01, "eta^2 / h_ij^2 in mu_ij", min=0.0, min_exclusive=True)
    balsara: bool = param(False, "Balsara shear switch")
    reconstruct: bool = param(False, "v_ij in mu_ij from the velocities linearly reconstructed "
                              "to the pair midpoint, van Leer limited (Frontiere et al. 2017, "
                              "Rosswog 2020): no viscosity in a smooth (linear) compression")


@dataclass(frozen=True)
class ConductivityParams:
    kind: str = param("price", "artificial conductivity (thermal diffusion of u)",
                      choices=("price",))
    alpha_u: float = param(1.0, "coefficient alpha_u of the conductivity term", min=0.0)


@dataclass(frozen=True)
class IntegratorParams:
    kind: str = param("leapfrog", "time integrator: kick-drift-kick leapfrog, or embedded "
                      "improved Euler (Heun) with error control", choices=("leapfrog", "heun"))
    courant: float = param(0.3, "Courant factor on h / (c + 1.2 (alpha c + beta mu_max))",
                           min=0.0, max=1.0, min_exclusive=True)
    force_factor: float = param(0.3, "factor of the force criterion sqrt(h / |a|)", min=0.0,
                                min_exclusive=True)
    energy_factor: float = param(0.3, "factor of the cooling criterion u / |du/dt| (du < 0)",
                                 min=0.0, min_exclusive=True)
    tolerance: float = param(1e-3, "Heun: error tolerance per step (|dx|/h, |dv| dt/h, |du|/u)",
                             min=0.0, min_exclusive=True)
    dt_max: float = param(0.0, "largest time step (0: no limit)", unit="time", min=0.0)
    block_levels: int = param(0, "leapfrog with block time steps: each particle steps at "
                              "dt_max / 2^k with up to this many levels k below the longest "
                              "(0: one global step)", min=0, max=30)
    block_ratio: int = param(4, "block time steps: neighbours' steps differ by at most this "
                             "factor (Saitoh-Makino limiter; 2 costs more and conserves "
                             "energy better in shocks)", choices=(2, 4, 8))
    dt_min: float = param(1e-12, "time-step floor: the run stops with a diagnosis below it",
                          unit="time", min=0.0)


@dataclass(frozen=True)
class GravityParams:
    G: float = param(1.0, "gravitational constant in code units", min=0.0, min_exclusive=True)
    method: str = param("tree", "Barnes-Hut tree, or direct summation (reference, small N)",
                        choices=("tree", "direct"))
    softening: str = param("kernel", "kernel: M4 particle-sphere (h_ij); plummer: epsilon; "
                           "none: point masses", choices=("kernel", "plummer", "none"))
    epsilon: float = param(0.01, "Plummer softening length", unit="length", min=0.0,
                           min_exclusive=True)
    h_grav: str = param("hydro", "gravitational h: the hydro h (floored by h_floor), or the "
                        "constant h_const", choices=("hydro", "constant"))
    h_const: float = param(0.05, "constant gravitational h (h_grav = 'constant')", unit="length",
                           min=0.0, min_exclusive=True)
    h_floor: float = param(0.0, "floor on the gravitational h", unit="length", min=0.0)
    n_neigh: int = param(50, "neighbour number of the k-th-neighbour h when there is no [hydro]",
                         min=1)
    theta: float = param(0.5, "opening angle of the geometric criterion (size / d < theta)",
                         min=0.0, max=2.0, min_exclusive=True)
    criterion: str = param("geometric", "node opening: geometric, or relative (GADGET: "
                           "G M l^2 / d^4 < alpha |a_old|)", choices=("geometric", "relative"))
    alpha: float = param(0.0025, "tolerance of the relative criterion", min=0.0,
                         min_exclusive=True)
    quadrupole: bool = param(True, "add node quadrupoles to the monopoles")


@dataclass(frozen=True)
class CheckpointParams:
    every_steps: int = param(0, "write a checkpoint every this many steps (0: off)", min=0)
    every_minutes: float = param(0.0, "write a checkpoint every this many minutes of wall "
                                 "clock (0: off)", unit="minutes", min=0.0)
    keep: int = param(2, "how many of the newest checkpoints to keep", min=1)


#: scene tables that map directly onto one parameter dataclass
TABLES: dict[str, type] = {
    "run": RunParams,
    "units": UnitsParams,
    "domain": DomainParams,
    "hydro": HydroParams,
    "eos": EosParams,
    "viscosity": ViscosityParams,
    "conductivity": ConductivityParams,
    "integrator": IntegratorParams,
    "gravity": GravityParams,
    "checkpoint": CheckpointParams,
}
BUILTIN_TABLES = tuple(TABLES)
ALL_TABLES = BUILTIN_TABLES + ("initial",)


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
    def needs_h(self) -> bool:
        """Smoothing lengths are computed: for hydro, or for kernel-softened gravity."""
        g = self.gravity
        return self.hydro is not None or (g is not None and g.softening == "kernel"
                                          and g.h_grav == "hydro")

    @property
    def energy_equation(self) -> bool:
        return self.eos is not None and self.eos.kind in ("ideal", "h2_he")


def _nearest(key: str, valid) -> str:
    close = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.5)
    if close:
        return f"did you mean '{close[0]}'?"
    return "valid keys: " + ", ".join(sorted(valid))


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _coerce(where: str, value: Any, tp) -> Any:
    """Check ``value`` against the annotation ``tp``; return it in canonical form."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):  # first alternative that accepts the value
        errors = []
        for alt in typing.get_args(tp):
            try:
                return _coerce(where, value, alt)
            except SceneError as exc:
                errors.append(str(exc).split(": ", 1)[-1])
        raise SceneError(f"{where} = {value!r}: " + " or ".join(errors))
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise SceneError(f"{where} = {value!r}: expected a list of {len(args)} "
                             f"{_type_name(args[0])} values")
        return tuple(_coerce(f"{where}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    if tp is bool:
        if not isinstance(value, bool):
            raise SceneError(f"{where} = {value!r}: expected true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{where} = {value!r}: expected an integer")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{where} = {value!r}: expected a number")
        if not math.isfinite(value):
            raise SceneError(f"{where} = {value!r}: expected a finite number")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise SceneError(f"{where} = {value!r}: expected a string")
        return value
    raise TypeError(f"unsupported parameter type {tp}")


def _check_range(where: str, value: Any, f: dataclasses.Field) -> None:
    m = f.metadata
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        bad = False
        if m.get("choices") is not None and v not in m["choices"]:
            bad = True
        if m.get("min") is not None and not isinstance(v, str):
            bad |= v <= m["min"] if m.get("min_exclusive") else v < m["min"]
        if m.get("max") is not None and not isinstance(v, str):
            bad |= v > m["max"]
        if bad:
            raise SceneError(f"{where} = {value!r}: allowed {allowed_text(f)}")


def build_params(table: str, cls: type, raw: dict, skip: tuple[str, ...] = ()) -> Any:
    """Validate one TOML table against a parameter dataclass."""
    if not isinstance(raw, dict):
        raise SceneError(f"[{table}] must be a table")
    fields = fields_of(cls)
    values = {}
    for key, value in raw.items():
        if key in skip:
            continue
        if key not in fields:
            raise SceneError(f"unknown key '{key}' in [{table}]: {_nearest(key, fields)}")
        where = f"{table}.{key}"
        v = _coerce(where, value, field_type(cls, key))
        _check_range(where, v, fields[key])
        values[key] = v
    return cls(**values)


def build_scene(raw: dict) -> Scene:
    """Validate a parsed TOML document and build the frozen :class:`Scene`."""
    from parsph.ics import GENERATORS  # the catalogue of initial conditions

    known = tuple(TABLES) + ("initial",)
    for table in raw:
        if table not in known:
            raise SceneError(f"unknown table [{table}]: {_nearest(table, known)}")
    tables = {name: build_params(name, cls, raw[name]) for name, cls in TABLES.items()
              if name in raw}
    initial = raw.get("initial")
    if not isinstance(initial, dict) or "kind" not in initial:
        raise SceneError("[initial] with a 'kind' key is required: "
                         "one of " + ", ".join(sorted(GENERATORS)))
    kind = initial["kind"]
    if kind not in GENERATORS:
        raise SceneError(f"initial.kind = {kind!r}: allowed one of "
                         + ", ".join(repr(k) for k in sorted(GENERATORS)))
    ic_params = build_params("initial", GENERATORS[kind].Params, initial, skip=("kind",))
    scene = Scene(run=tables.get("run", RunParams()), domain=tables.get("domain", DomainParams()),
                  initial_kind=kind, initial=ic_params,
                  integrator=tables.get("integrator", IntegratorParams()),
                  checkpoint=tables.get("checkpoint", CheckpointParams()),
                  units=tables.get("units"),
                  hydro=tables.get("hydro"), eos=tables.get("eos"),
                  viscosity=tables.get("viscosity"), conductivity=tables.get("conductivity"),
                  gravity=tables.get("gravity"),
                  extra={t: v for t, v in tables.items() if t not in BUILTIN_TABLES},
                  source=copy.deepcopy(raw))
    _check_combination(scene)
    return scene


def _check_combination(s: Scene) -> None:
    if s.hydro is not None and s.eos is None:
        raise SceneError("[hydro] needs an [eos] table (kind = 'ideal', 'isothermal', "
                         "'polytropic', 'barotropic' or 'h2_he')")
    _check_units_and_eos(s)
    if s.integrator.block_levels > 0 and s.integrator.kind != "leapfrog":
        raise SceneError(f"integrator.block_levels = {s.integrator.block_levels} needs "
                         f"kind = 'leapfrog' (block steps are a leapfrog; '{s.integrator.kind}' "
                         "has one step for all)")
    if s.eos is not None and s.hydro is None:
        raise SceneError("[eos] is set but [hydro] is not: add [hydro] or remove [eos]")
    if s.viscosity is not None and s.hydro is None:
        raise SceneError("[viscosity] needs [hydro]")
    if s.conductivity is not None and not s.energy_equation:
        raise SceneError("[conductivity] diffuses internal energy: it needs [hydro] and an "
                         "[eos] with an energy equation (kind = 'ideal' or 'h2_he')")
    if s.hydro is None and s.gravity is None and not s.extra:
        raise SceneError("nothing to compute: the scene switches on no force ([hydro], [gravity])")
    d = s.domain
    if s.gravity is not None:
        if d.dim != 3 or any(d.periodic):
            raise SceneError("[gravity] needs domain.dim = 3 and open boundaries "
                             "(periodic gravity is not implemented)")
        if s.gravity.softening == "none" and s.integrator.dt_max <= 0:
            raise SceneError("gravity.softening = 'none' has no length for the time step: "
                             "set integrator.dt_max")
    for k in range(3):
        if d.periodic[k] and not d.box_lo[k] < d.box_hi[k]:
            raise SceneError(f"domain.box_hi[{k}] must exceed domain.box_lo[{k}] on a periodic axis")
        if d.periodic[k] and k >= d.dim:
            raise SceneError(f"domain.periodic[{k}] = true, but the scene has dim = {d.dim}")


def _check_units_and_eos(s: Scene) -> None:
    from parsph.units import Units

    units = Units.from_scene(s.units)  # unknown unit names fail here, before any run
    if units.physical and s.gravity is not None and s.gravity.G != 1.0:
        raise SceneError(f"gravity.G = {s.gravity.G:g} with physical [units]: the time unit is "
                         "chosen so that G = 1 in code units; remove gravity.G")
    e = s.eos
    if e is None:
        return
    if e.kind == "h2_he":
        if not units.physical:
            raise SceneError("eos.kind = 'h2_he' needs physical units: set [units] mass and "
                             "length (e.g. mass = 'msun', length = 'au')")
        if e.X + e.Y > 1.0:
            raise SceneError(f"eos.X + eos.Y = {e.X + e.Y:g}: the mass fractions exceed 1")
    if e.kind == "barotropic" and not e.rho_1 < e.rho_2 < e.rho_3:
        raise SceneError(f"eos: barotropic thresholds must rise, rho_1 < rho_2 < rho_3 "
                         f"(got {e.rho_1:g}, {e.rho_2:g}, {e.rho_3:g})")


def catalogue() -> dict[str, Path]:
    """Scene files shipped in parsph/scenes, by name."""
    root = resources.files("parsph.scenes")
    return {Path(p.name).stem: Path(str(p)) for p in root.iterdir() if p.name.endswith(".toml")}


def scene_description(path: Path) -> str:
    """First comment line of a scene file."""
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").strip()
    return ""


def resolve(name_or_path: str) -> Path:
    cat = catalogue()
    if name_or_path in cat:
        return cat[name_or_path]
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise SceneError(f"scene file '{p}' does not exist")
        return p
    raise SceneError(f"'{name_or_path}' is neither a scene file nor a catalogue scene: "
                     f"{_nearest(name_or_path, cat)}")


def read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: invalid TOML: {exc}") from None
    except OSError as exc:
        raise SceneError(f"cannot read scene '{path}': {exc.strerror}") from None


def apply_overrides(raw: dict, sets: list[str]) -> dict:
    """Apply ``table.key=value`` overrides (value in TOML syntax, bare words as strings).

    ``table=off`` removes a table, i.e. switches its effect off."""
    out = copy.deepcopy(raw)
    for item in sets:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected table.key=value or table=off")
        lhs, text = item.split("=", 1)
        lhs = lhs.strip()
        if "." not in lhs:
            if text.strip() != "off":
                raise SceneError(f"--set {item!r}: expected table.key=value or table=off")
            out.pop(lhs, None)
            continue
        table, key = lhs.split(".", 1)
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out.setdefault(table, {})
        if not isinstance(out[table], dict):
            raise SceneError(f"--set {item!r}: [{table}] is not a table")
        out[table][key] = value
    return out


def load_scene(name_or_path: str | None, sets: list[str] | None = None) -> Scene:
    """Load a catalogue scene or TOML file, apply overrides, validate."""
    path = resolve(name_or_path or "default")
    return build_scene(apply_overrides(read_toml(path), sets or []))
