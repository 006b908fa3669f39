"""Initial-condition generators, selected by ``[initial] kind``.

A generator is a class with a ``Params`` dataclass (its keys in ``[initial]``)
and ``generate(params, scene) -> dict`` returning arrays ``pos`` (n, 3),
``vel`` (n, 3), ``mass`` (n,) and, where the scene has an energy equation,
``u`` (n,). Generators are deterministic for a given seed; particle IDs are
assigned by the engine in generation order.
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

__all__ = ["GENERATORS"]
