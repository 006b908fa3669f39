"""Initial-condition generators, selected by ``[initial] kind``.

A generator is a class with a ``Params`` dataclass (its keys in ``[initial]``)
and ``generate(params, scene) -> dict`` returning arrays ``pos`` (n, 3),
``vel`` (n, 3), ``mass`` (n,) and, where the scene has an energy equation,
``u`` (n,). Generators are deterministic for a given seed; particle IDs are
assigned by the engine in generation order.

Generators are pure: they run no simulation. A generator that starts from a
stored glass or relaxed star also has ``requirements(params, scene) -> list``
of requests (:class:`parsph.ics.glass.GlassRequest`,
:class:`parsph.ics.relax.RelaxedStarRequest`: hashable, each with its cache
``path``), which :mod:`parsph.prepare` makes before the engine generates; a
generator whose input is not stored raises a SceneError saying how to make it.
"""
from __future__ import annotations

from parsph.ics.cloud import RotatingCloud
from parsph.ics.embedded import EmbeddedPolytrope
from parsph.ics.encounter import Encounter
from parsph.ics.from_file import FromFile
from parsph.ics.generators import (CollidingStreams, Lattice, Noh, RandomSphere, Sedov,
                                   ShockTube)
from parsph.ics.glass import Glass, RandomBox
from parsph.ics.gravitating import Evrard, Plummer, Polytrope

GENERATORS = {g.kind: g for g in (ShockTube, Sedov, CollidingStreams, Lattice, RandomSphere,
                                  Noh, RandomBox, Glass, Evrard, Plummer, Polytrope,
                                  RotatingCloud, Encounter, EmbeddedPolytrope, FromFile)}

#: the generators that read stored inputs, and the function that names them
REQUIREMENTS = {g.kind: g.requirements for g in (Sedov, Glass, Evrard, Polytrope,
                                                 RotatingCloud, Encounter, EmbeddedPolytrope)}


def requirements(scene) -> list:
    """The stored inputs the scene's generator reads, without repeats, in the
    order it asks for them (empty for most kinds)."""
    find = REQUIREMENTS.get(scene.initial_kind)
    return list(dict.fromkeys(find(scene.initial, scene))) if find else []


__all__ = ["GENERATORS", "REQUIREMENTS", "requirements"]
