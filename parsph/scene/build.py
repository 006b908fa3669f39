"""A parsed scene document -> the frozen :class:`Scene`: every table validated, then
the tables checked against each other (what needs what, what excludes what).

A table that is absent is an effect that is off. Validation is deterministic,
so every MPI rank reaches the same verdict without communicating.
"""
from __future__ import annotations

import copy

from parsph.errors import SceneError
from parsph.scene.model import Scene
from parsph.scene.tables import (BUILTIN_TABLES, TABLES, CheckpointParams, DomainParams,
                                 IntegratorParams, RunParams)
from parsph.scene.validate import build_params, nearest


def build_scene(raw: dict) -> Scene:
    """Validate a parsed TOML document and build the frozen :class:`Scene`."""
    from parsph.ics import GENERATORS  # the catalogue of initial conditions

    known = tuple(TABLES) + ("initial",)
    for table in raw:
        if table not in known:
            raise SceneError(f"unknown table [{table}]: {nearest(table, known)}")
    tables = {name: build_params(name, cls, raw[name]) for name, cls in TABLES.items()
              if name in raw}
    initial = raw.get("initial")
    if not isinstance(initial, dict) or "kind" not in initial:
        raise SceneError("[initial] with a 'kind' key is required: "
                         "one of " + ", ".join(sorted(GENERATORS)))
    kind = initial["kind"]
    if not isinstance(kind, str) or kind not in GENERATORS:
        raise SceneError(f"initial.kind = {kind!r}: allowed one of "
                         + ", ".join(repr(k) for k in sorted(GENERATORS)))
    try:
        ic_params = build_params("initial", GENERATORS[kind].Params, initial, skip=("kind",))
    except SceneError as exc:
        if not str(exc).startswith("unknown key"):
            raise
        # a kind changed alone keeps the keys of the kind before it
        raise SceneError(f"{exc} (those of initial.kind = '{kind}'; to change the kind, "
                         f"start the table afresh: --set initial=off --set "
                         f"initial.kind={kind} ...)") from None
    scene = Scene(run=tables.get("run", RunParams()), domain=tables.get("domain", DomainParams()),
                  initial_kind=kind, initial=ic_params,
                  integrator=tables.get("integrator", IntegratorParams()),
                  checkpoint=tables.get("checkpoint", CheckpointParams()),
                  units=tables.get("units"),
                  hydro=tables.get("hydro"), eos=tables.get("eos"),
                  viscosity=tables.get("viscosity"), conductivity=tables.get("conductivity"),
                  gravity=tables.get("gravity"), radiation=tables.get("radiation"),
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
    if 0.0 < s.integrator.block_contrast < 1.0:
        raise SceneError(f"integrator.block_contrast = {s.integrator.block_contrast:g} must be "
                         "0 (off) or at least 1: a neighbour's criterion may only shorten a "
                         "step")
    if s.eos is not None and s.hydro is None:
        raise SceneError("[eos] is set but [hydro] is not: add [hydro] or remove [eos]")
    if s.viscosity is not None and s.hydro is None:
        raise SceneError("[viscosity] needs [hydro]")
    if s.run.stop_density > 0.0 and s.hydro is None:
        raise SceneError("run.stop_density stops on the SPH density: it needs [hydro]")
    if s.conductivity is not None and not s.energy_equation:
        raise SceneError("[conductivity] diffuses internal energy: it needs [hydro] and an "
                         "[eos] with an energy equation (kind = 'ideal' or 'h2_he')")
    if s.radiation is not None:
        _check_radiation(s)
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
        _check_gradh_gravity(s)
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
    if e.kind == "ideal" and e.gamma <= 1.0:
        raise SceneError(f"eos.gamma = {e.gamma:g}: kind = 'ideal' needs gamma > 1 "
                         "(u = P / ((gamma - 1) rho))")
    if e.kind == "h2_he":
        if not units.physical:
            raise SceneError("eos.kind = 'h2_he' needs physical units: set [units] mass and "
                             "length (e.g. mass = 'msun', length = 'au')")
        if e.X + e.Y > 1.0:
            raise SceneError(f"eos.X + eos.Y = {e.X + e.Y:g}: the mass fractions exceed 1")
    if e.kind == "barotropic" and not e.rho_1 < e.rho_2 < e.rho_3:
        raise SceneError(f"eos: barotropic thresholds must rise, rho_1 < rho_2 < rho_3 "
                         f"(got {e.rho_1:g}, {e.rho_2:g}, {e.rho_3:g})")


def _check_gradh_gravity(s) -> None:
    g = s.gravity
    if g.h_grav == "gradh" and s.hydro is not None:
        raise SceneError("gravity.h_grav = 'gradh' is for scenes without [hydro]: with "
                         "[hydro], set hydro.formulation = 'gradh' (gravity.h_grav = 'hydro')")
    if g.h_grav == "gradh" and g.softening != "kernel":
        raise SceneError("gravity.h_grav = 'gradh' needs gravity.softening = 'kernel'")
    if s.gradh and g.softening == "kernel" and g.h_grav != "constant" and g.h_floor > 0:
        raise SceneError("grad-h softening follows h itself (its correction terms assume no "
                         "floor): set gravity.h_floor = 0")


def _check_radiation(s) -> None:
    r = s.radiation
    if s.eos is None or s.eos.kind != "h2_he":
        raise SceneError(f"[radiation] kind = '{r.kind}' needs the tabulated gas: [hydro] and "
                         "[eos] kind = 'h2_he' (temperatures in kelvin, physical [units])")
    if r.kind in ("pseudo_cloud", "hybrid") and s.gravity is None:
        raise SceneError(f"[radiation] kind = '{r.kind}' estimates each particle's optical "
                         "depth from its gravitational potential: it needs [gravity]")
    if s.integrator.block_levels > 0:
        raise SceneError("[radiation] updates u implicitly over one global step: set "
                         "integrator.block_levels = 0")
