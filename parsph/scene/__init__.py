"""Scenes: TOML files loaded into frozen, validated dataclasses.

Every table is checked against the parameter dataclass of what it switches on
(:mod:`parsph.params`): unknown keys name the nearest valid key, wrong types
and ranges name the key, the value and what is allowed. A table that is absent
is an effect that is off. Validation is deterministic, so every MPI rank
reaches the same verdict without communicating.

The parts: :mod:`~parsph.scene.tables` (the parameter dataclasses and the
table registry), :mod:`~parsph.scene.model` (the :class:`Scene`),
:mod:`~parsph.scene.validate` (one table), :mod:`~parsph.scene.build` (a whole
document), :mod:`~parsph.scene.overrides` (``--set``) and
:mod:`~parsph.scene.load` (the catalogue and scene files).
"""
from parsph.scene.build import build_scene
from parsph.scene.load import catalogue, load_scene, read_toml, resolve, scene_description
from parsph.scene.model import Scene
from parsph.scene.overrides import apply_overrides
from parsph.scene.tables import (ALL_TABLES, BUILTIN_TABLES, TABLES, CheckpointParams,
                                 ConductivityParams, DomainParams, EosParams, GravityParams,
                                 HydroParams, IntegratorParams, RunParams, UnitsParams,
                                 ViscosityParams)
from parsph.scene.validate import build_params

__all__ = [
    "ALL_TABLES", "BUILTIN_TABLES", "TABLES",
    "CheckpointParams", "ConductivityParams", "DomainParams", "EosParams", "GravityParams",
    "HydroParams", "IntegratorParams", "RunParams", "UnitsParams", "ViscosityParams",
    "Scene", "apply_overrides", "build_params", "build_scene", "catalogue", "load_scene",
    "read_toml", "resolve", "scene_description",
]
