"""What every ``parsph bench`` result shares: the JSON file it is written to and
the energy error measured across the timed work."""
from __future__ import annotations

import json
from typing import Any, Callable

from parsph import measure
from parsph.errors import ParsphError


def write_json(path: str | None, result: dict) -> None:
    """``result`` as indented JSON at ``path`` (nothing when no path is given)."""
    if path:
        try:
            with open(path, "w") as f:
                json.dump(result, f, indent=2)
        except OSError as exc:  # the figures were printed: say where they could not go
            raise ParsphError(f"cannot write the result to {path}: {exc.strerror}") from None


def energy_key(scene) -> str:
    """The total energy a run conserves: E_tot itself without gravity and with grad-h
    SPH (its force is the gradient of the energy); with the thesis's SPH and gravity,
    E_tot_int, whose potential is integrated in time."""
    return "E_tot_int" if scene.gravity is not None and not scene.gradh else "E_tot"


def energy_error(e0: dict, e1: dict, key: str) -> float:
    """|E_1 - E_0| / |E_0| of the total energy ``key`` (see :func:`energy_key`)."""
    return abs(e1[key] - e0[key]) / max(abs(e0[key]), 1e-300)


def timed_energy(sim, work: Callable[[], Any]) -> tuple[float, float]:
    """(wall seconds of ``work()`` with the ranks lined up at both ends, the relative
    change of the total energy of ``sim`` across it)."""
    from parsph.io.diagnostics import conserved

    e0 = conserved(sim.view)
    _, wall = measure.timed(work, sim.domain.barrier)
    e1 = conserved(sim.view)
    return wall, energy_error(e0, e1, energy_key(sim.scene))
