"""Initial-condition generators, selected by ``[initial] kind``.

A generator is a class with a ``Params`` dataclass (its keys in ``[initial]``)
and ``generate(params, scene, share=Share(0, 1)) -> dict`` returning, for the
rows [lo, hi) = ``share.rows(n)`` of its whole set of n particles
(:class:`parsph.ics.share.Share`: rank r of P gets [r n // P, (r + 1) n // P)),
arrays ``pos`` (m, 3), ``vel`` (m, 3), ``mass`` (m,), ``id`` (m,) int64 (the
global generation index, or a file's ParticleIDs) and, where the scene has an
energy equation, ``u`` (m,). Every rank generates only its own rows, with
memory in proportion to them (plus tables of O(n^(2/3))), and those rows are
bit for bit the rows of the whole set for any rank count: a row is a function
of its index (lattices unravel it; the uniform ball's index is its radius rank,
from a histogram of the lattice's integer squared radii; random draws are
addressed by index, :func:`parsph.ics.share.uniforms`, without rejection);
stored glasses, relaxed stars and IC files are read by hyperslab; sums over all
particles (centres of mass, Sedov's weights) are streamed over fixed chunks.
Two build more than their rows: a ball cut from a glass (``base = "glass"``)
ranks the whole cube by radius, and ``embedded_polytrope`` builds its star and
shell whole (the shell's inner radius is the whole star's surface spacing);
both then keep only their rows. Generators are deterministic for a given seed.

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
from parsph.ics.gravitating import Evrard, Polytrope
from parsph.ics.plummer import Plummer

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
