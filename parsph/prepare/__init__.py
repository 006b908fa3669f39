"""Work above the engine that makes initial conditions needing a run of their
own: stored glasses and relaxed stars (and the hydrostatic models of stars,
which need the run's EOS).

A generator names what it reads (``parsph.ics.requirements(scene)``);
:func:`prepare` makes each missing input once per job, collectively on the
job's ranks (a normal domain-decomposed run: the same bits on any rank
count), and rank 0 stores it in the cache, so that every rank and every later
run reads it. An input that itself starts from a stored one (a relaxed star
from a glass ball) has that made first. :func:`simulation` prepares and then
builds the :class:`parsph.engine.Simulation`.

The engine and the generators never import this package.
"""
from __future__ import annotations

from parsph.errors import ParsphError, RunError
from parsph.ics import requirements
from parsph.ics.glass import GlassRequest
from parsph.ics.relax import RelaxedStarRequest
from parsph.ics.star_model import StarModelRequest
from parsph.parallel import Domain
from parsph.prepare.glass import glass_scene, make_glass
from parsph.prepare.star import make_model, make_star

#: per request kind: the raw scene whose run makes it (its own requirements are
#: made first; a star's model has the scene of its EOS, with none) and the
#: collective maker
MAKERS = {GlassRequest: (lambda r: glass_scene(r.n, r.n_neigh, r.seed), make_glass),
          RelaxedStarRequest: (lambda r: r.raw, make_star),
          StarModelRequest: (lambda r: r.raw, make_model)}

#: rounds of requirements per scene: an input may be named only once another is
#: stored (the medium's glass around an embedded star is sized by the star)
MAX_ROUNDS = 4
#: inputs of inputs of ... (a relaxed star's glass ball is depth 2)
MAX_DEPTH = 4


def missing(scene) -> list:
    """The scene's requirements that are not stored yet (this process's view)."""
    return [r for r in requirements(scene) if not _stored(r)]


def _stored(req) -> bool:
    """Whether a requirement is stored: its own check where it has one (a glass file
    must also be readable), else that its file exists."""
    check = getattr(req, "stored", None)
    return check() if check is not None else req.path.exists()


def prepare(scene, comm=None) -> None:
    """Make and store every missing input of the scene, collectively over
    ``comm`` (default: all ranks). Returns on every rank once all are stored."""
    _prepare(scene, Domain(comm), comm, 0)


def _prepare(scene, domain: Domain, comm, depth: int) -> None:
    if depth > MAX_DEPTH:
        raise RunError(f"scene '{scene.run.name}': its prepared inputs nest deeper than "
                       f"{MAX_DEPTH} levels")
    for _ in range(MAX_ROUNDS):
        todo = _agreed(domain, lambda: missing(scene))
        if not todo:
            return
        for req in todo:
            raw_of, make = MAKERS[type(req)]
            try:
                _prepare(_build(raw_of(req)), domain, comm, depth + 1)
                make(req, comm)
            except ParsphError as exc:  # say which input failed: its scene is not the user's
                raise type(exc)(f"preparing {req.describe()}: {exc}") from None
    raise RunError(f"scene '{scene.run.name}': its inputs are still missing after "
                   f"{MAX_ROUNDS} rounds of preparation: {', '.join(map(str, missing(scene)))}")


def _build(raw: dict):
    from parsph.scene import build_scene

    return build_scene(raw)


def _agreed(domain: Domain, compute):
    """``compute()`` on rank 0, the same answer (or error) on every rank: the
    ranks must walk the same list of collective preparations."""
    result = error = None
    if domain.is_root:
        try:
            result = compute()
        except ParsphError as exc:
            error = exc
    result, error = domain.bcast((result, error))
    if error is not None:
        raise error
    return result


def simulation(scene, comm=None, **kwargs):
    """Prepare the scene's inputs, then ``parsph.engine.Simulation(scene, comm=comm,
    **kwargs)`` (a run given its own ``store`` prepares nothing)."""
    from parsph.engine import Simulation

    if kwargs.get("store") is None:
        prepare(scene, comm)
    return Simulation(scene, comm=comm, **kwargs)


def run_scene(scene, comm=None, prepare_inputs: bool = True, **kwargs):
    """The run path of ``parsph run`` and ``parsph.run``: make the scene's missing
    inputs (unless ``prepare_inputs`` is False: then a missing one is a one-line
    error), build the ``Simulation`` (``kwargs``: out_dir, quiet, overwrite) and
    run it to its end. Returns the finished Simulation."""
    from parsph.engine import Simulation

    if prepare_inputs:
        prepare(scene, comm)
    sim = Simulation(scene, comm=comm, **kwargs)
    sim.run()
    return sim


__all__ = ["prepare", "simulation", "run_scene", "missing", "MAKERS"]
