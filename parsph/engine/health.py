"""Diagnoses that stop a run with a clear message and a diagnostic snapshot:
a time step below the floor, or the first non-finite value."""
from __future__ import annotations

import numpy as np

from parsph.errors import RunError
from parsph.parallel import Domain
from parsph.particles import ParticleStore

#: the fields checked after every step
CHECKED = ("pos", "vel", "acc", "h", "rho", "u", "du", "P", "cs")


def check_dt(dt: float, dt_min: float, output) -> None:
    """Stop with a diagnosis (and a diagnostic snapshot) when dt is below dt_min."""
    if not dt >= dt_min:
        snap = output.diagnostic_snapshot("dt_collapse")
        raise RunError(output.dt_collapse_message(dt, snap))


def first_non_finite(store: ParticleStore, own: slice):
    """(field, count, id, position, h) of this rank's first non-finite value, or None."""
    for name in CHECKED:
        if name in store:
            arr = store[name][own]
            # a finite sum means every value is finite (an inf or a NaN makes it inf or
            # NaN; a sum that overflows only sends the field to the full test below):
            # the full test of the (n, 3) fields took a few ms a step at 64,000
            with np.errstate(all="ignore"):
                total = arr.sum()
            if np.isfinite(total):
                continue
            ok = np.isfinite(arr) if arr.ndim == 1 else np.isfinite(arr).all(axis=1)
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                h = float(store["h"][own][i]) if "h" in store else 0.0
                return (name, int((~ok).sum()), int(store["id"][own][i]),
                        store["pos"][own][i].tolist(), h)
    return None


def check_finite(store: ParticleStore, domain: Domain, output) -> None:
    """Stop with a diagnosis and a diagnostic snapshot at the first non-finite value
    (collective: every rank stops)."""
    mine = first_non_finite(store, domain.owned)
    if not domain.any(mine is not None):  # one flag per step; the details only on failure
        return
    found = [b for b in domain.allgather(mine) if b is not None]
    if found:
        name = found[0][0]
        count = sum(b[1] for b in found if b[0] == name)
        snap = output.diagnostic_snapshot("non_finite")
        raise RunError(output.non_finite_message(found[0], count, snap))
