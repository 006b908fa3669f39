"""ParticleStore: a struct of arrays whose fields are declared by the active effects.

Only declared fields exist: an effect that is off allocates nothing. Every
field is described once in ``FIELDS`` (shape per particle, dtype, snapshot
dataset name, meaning, unit) so snapshots, checkpoints and ``parsph info`` agree.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FieldSpec:
    tail: tuple[int, ...]
    dtype: type
    dataset: str | None  # snapshot dataset under /PartType0, None: not written
    doc: str
    #: (length, mass, time) exponents of the field's unit (snapshot cgs factors)
    dims: tuple[int, int, int] = (0, 0, 0)


FIELDS: dict[str, FieldSpec] = {
    "pos": FieldSpec((3,), np.float64, "Coordinates", "position", dims=(1, 0, 0)),
    "vel": FieldSpec((3,), np.float64, "Velocities", "velocity", dims=(1, 0, -1)),
    "mass": FieldSpec((), np.float64, "Masses", "particle mass", dims=(0, 1, 0)),
    "id": FieldSpec((), np.int64, "ParticleIDs", "unique particle ID"),
    "acc": FieldSpec((3,), np.float64, "Accelerations", "total acceleration", dims=(1, 0, -2)),
    "h": FieldSpec((), np.float64, "SmoothingLength", "smoothing length", dims=(1, 0, 0)),
    "rho": FieldSpec((), np.float64, "Density", "SPH density", dims=(-3, 1, 0)),
    "P": FieldSpec((), np.float64, "Pressure", "pressure", dims=(-1, 1, -2)),
    "cs": FieldSpec((), np.float64, "SoundSpeed", "sound speed", dims=(1, 0, -1)),
    "prho2": FieldSpec((), np.float64, None, "P / rho^2, scratch of the force loop"),
    "u": FieldSpec((), np.float64, "InternalEnergy", "specific internal energy", dims=(2, 0, -2)),
    "du": FieldSpec((), np.float64, "InternalEnergyRate", "du/dt", dims=(2, 0, -3)),
    "mumax": FieldSpec((), np.float64, None, "max_j |mu_ij| of the viscous time step"),
    "divv": FieldSpec((), np.float64, "VelocityDivergence", "div v", dims=(0, 0, -1)),
    "curlv": FieldSpec((), np.float64, "VelocityCurl", "|curl v|", dims=(0, 0, -1)),
    "balsara": FieldSpec((), np.float64, "BalsaraSwitch", "Balsara switch f"),
    "gradv": FieldSpec((3, 3), np.float64, None, "velocity gradient d v_a / d x_b "
                       "(viscosity reconstruction)"),
    "omega": FieldSpec((), np.float64, "GradhOmega", "grad-h Omega = 1 + (h / (d rho)) "
                       "drho/dh"),
    "zeta": FieldSpec((), np.float64, None, "grad-h: G zeta / (2 Omega), the softening term's "
                      "coefficient", dims=(5, -1, -2)),
    "phi": FieldSpec((), np.float64, "Potential", "gravitational potential", dims=(2, 0, -2)),
    "agrav": FieldSpec((3,), np.float64, "GravAccelerations", "gravitational acceleration",
                       dims=(1, 0, -2)),
    "vpred": FieldSpec((3,), np.float64, None, "velocity predicted to the force time"),
    "upred": FieldSpec((), np.float64, None, "u predicted to the force time"),
    "wgrav": FieldSpec((), np.float64, None, "block time steps: m v . a_grav at the particle's "
                       "last step boundary (the time-integrated potential energy)"),
    "tick_begin": FieldSpec((), np.int64, None, "block time steps: start of the particle's "
                            "step on the cycle's integer timeline"),
    "tick_end": FieldSpec((), np.int64, None, "block time steps: end of the particle's step"),
    "T": FieldSpec((), np.float64, "Temperature", "gas temperature (radiation) [K]"),
    "kappa": FieldSpec((), np.float64, "Opacity", "Rosseland mean opacity (radiation) "
                       "[cm^2/g]"),
    "tau": FieldSpec((), np.float64, "OpticalDepth", "optical-depth estimate (radiation): "
                     "kappa_R Sigma of the pseudo-cloud, or kappa_R rho h (fld)"),
    "ustart": FieldSpec((), np.float64, None, "u at the start of the step (the pseudo-cloud's "
                        "implicit update)", dims=(2, 0, -2)),
    "cost": FieldSpec((), np.int64, None, "interactions in the last force evaluation (load balance)"),
}


class ParticleStore:
    """Arrays of one set of particles, all of the same length, kept in one order."""

    def __init__(self, n: int, names: list[str] | tuple[str, ...]) -> None:
        self.n = n
        self._arrays: dict[str, np.ndarray] = {}
        for name in names:
            spec = FIELDS[name]
            self._arrays[name] = np.zeros((n,) + spec.tail, dtype=spec.dtype)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._arrays[name]
        except KeyError:
            raise KeyError(f"field '{name}' is not allocated: no active effect declares it") from None

    def __setitem__(self, name: str, value: np.ndarray) -> None:
        arr = self[name]
        arr[...] = value

    def __contains__(self, name: str) -> bool:
        return name in self._arrays

    @property
    def names(self) -> list[str]:
        return list(self._arrays)

    def add(self, name: str) -> None:
        """Allocate the declared field ``name`` (zeros)."""
        spec = FIELDS[name]
        self._arrays[name] = np.zeros((self.n,) + spec.tail, dtype=spec.dtype)

    def keep_only(self, names) -> None:
        """Drop every field not in ``names``."""
        self._arrays = {k: v for k, v in self._arrays.items() if k in names}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "ParticleStore":
        """A store holding exactly these arrays (all of one length)."""
        n = next(iter(arrays.values())).shape[0] if arrays else 0
        store = cls(0, ())
        store.n = n
        store._arrays = dict(arrays)
        return store

    def rows(self, sel) -> dict[str, np.ndarray]:
        return {k: v[sel] for k, v in self._arrays.items()}

    def permute(self, order: np.ndarray) -> None:
        """Reorder every field by the permutation ``order`` (into new arrays). np.take
        along the rows, not ``arr[order]``: numpy's fancy indexing of an (n, 3) array is
        4x slower (the box's 16 fields at 64,000: 2.4-2.8 ms against 5.0-5.8, one
        machine state; docs/performance.md, 2026-12-22)."""
        for name, arr in self._arrays.items():
            self._arrays[name] = np.take(arr, order, axis=0)
