"""The stored relaxed stars: what relaxes one star, where the result is kept,
and reading and writing it.

A stretched ball follows the Lane-Emden density only on average: the SPH
density of its particles is noisy and, near the surface and the centre, off
the analytic profile, so a star started from it rings. Relaxation lets the
star find the equilibrium SPH itself supports: the star is evolved alone with
the same kernel, neighbour number and gravity as the run, with a barotropic
P = K rho^(1 + 1/n) (entropy held at the Lane-Emden value, so the star can
neither heat nor cool while it settles), and every velocity is damped after
each step,

    v <- v exp(-dt / t_damp),

for a time t_relax (the run itself is :mod:`parsph.prepare.star`, above the
engine). The relaxed positions start the run at rest, with
u_i = K rho_i^(1/n) / (gamma - 1) from the relaxed SPH densities rho_i, so
that P_i = K rho_i^(1 + 1/n) is exactly the pressure the star settled with.

A star of another EOS (a hydrostatic model, :mod:`parsph.ics.star_model`)
relaxes with the run's own [eos]: a barotrope is its own adiabat; the h2_he
gas follows its energy equation (the damped motions heat it a little), and
the run starts from u_i on the model's adiabat at the relaxed rho_i, the
model's entropy, as a polytrope's does.

The relaxed star is stored (``$PARSPH_CACHE/relaxed`` or
``~/.cache/parsph/relaxed``), one HDF5 file per relaxation scene (a hash of
its tables, its EOS among them, and t_damp), and reused bit for bit: every
rank of a job and every later run reads the same particles, so results do not
depend on the rank count.
"""
from __future__ import annotations

import copy
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from parsph.ics.glass import cache_root, missing

#: tables of the run that shape the equilibrium (the rest -- run, output,
#: checkpoint, eos -- is replaced or irrelevant; units stay, for an EOS in cgs)
KEPT_TABLES = ("domain", "hydro", "viscosity", "gravity", "units", "integrator")


def relaxation_scene(source: dict, initial: dict, eos: dict, t_relax: float) -> dict:
    """The raw scene that relaxes one star: the run's hydro, viscosity and gravity,
    the EOS it relaxes with (a polytrope: the barotropic P = K rho^(1 + 1/n) of its
    Lane-Emden K; any other star: the run's own [eos]), the unrelaxed star."""
    raw = {t: copy.deepcopy(source[t]) for t in KEPT_TABLES if t in source}
    raw["run"] = {"name": "relax", "t_end": t_relax, "snapshots": False, "output_every": 0}
    raw["eos"] = copy.deepcopy(eos)
    raw["initial"] = dict(initial, kind="polytrope", relax=0.0)
    raw.setdefault("domain", {}).pop("rebalance", None)
    # the damping acts on synchronised velocities after each step: global steps
    raw.get("integrator", {}).pop("block_levels", None)
    raw.get("integrator", {}).pop("block_ratio", None)
    # an [integrator] emptied here is no table: the same star, the same stored file
    # ([domain] stays as it always was, present even if empty: the stored keys hold)
    if raw.get("integrator") == {}:
        del raw["integrator"]
    return raw


def relaxed_path(raw: dict, t_damp: float) -> Path:
    """One file per relaxation scene (its EOS included) and damping time. The name
    hashes the numbers to 10 significant digits: a Lane-Emden K differs in its last
    bits between scipy versions, and the same star must keep its file."""
    text = json.dumps({"scene": _rounded(raw), "t_damp": _rounded(t_damp)}, sort_keys=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    return cache_root() / "relaxed" / f"{_kind(raw)}_{raw['initial'].get('n', 'n')}_{digest}.h5"


def _rounded(value):
    """``value`` with every float rounded to 10 significant digits (for hashing)."""
    if isinstance(value, float):
        return float(f"{value:.10g}")
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v) for v in value]
    return value


def _kind(raw: dict) -> str:
    """'polytrope' (relaxed with its own P = K rho^gamma), or 'star_<eos kind>'."""
    kind = raw.get("eos", {}).get("kind", "ideal")
    return "polytrope" if kind == "polytropic" else f"star_{kind}"


@dataclass(frozen=True)
class RelaxedStarRequest:
    """A stored relaxed star: the relaxation scene (as sorted JSON, so the
    request is hashable) evolved with damping time t_damp."""

    scene_json: str
    t_damp: float

    @classmethod
    def of(cls, raw: dict, t_damp: float) -> "RelaxedStarRequest":
        return cls(json.dumps(raw, sort_keys=True), float(t_damp))

    @property
    def raw(self) -> dict:
        return json.loads(self.scene_json)

    @property
    def path(self) -> Path:
        return relaxed_path(self.raw, self.t_damp)

    def describe(self) -> str:
        raw = self.raw
        what = "polytrope" if _kind(raw) == "polytrope" else f"{raw['eos']['kind']} star"
        return (f"a relaxed {what} of {raw['initial'].get('n', '?')} particles "
                f"(t_relax {raw['run']['t_end']:.4g}, damping time {self.t_damp:.4g})")


def relaxed_polytrope(req: RelaxedStarRequest, lo: int = 0, hi: int | None = None) -> dict:
    """Rows lo..hi (default: all) of the stored relaxed star, ``pos`` and ``rho``
    in particle-ID order, read as hyperslabs."""
    path = req.path
    if not path.exists():
        raise missing(req.describe(), path)
    with h5py.File(path, "r") as f:
        return {"pos": f["Coordinates"][lo:hi], "rho": f["Density"][lo:hi]}


def write_relaxed(req: RelaxedStarRequest, out: dict) -> None:
    """Store a relaxed star (``pos``, ``rho`` in particle-ID order, the
    E_kin/|E_grav| ``history`` and the step count)."""
    path = req.path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    with h5py.File(tmp, "w") as f:
        f["Coordinates"] = out["pos"]
        f["Density"] = out["rho"]
        f["VirialHistory"] = np.asarray(out["history"])
        f.attrs["scene"] = req.scene_json
        f.attrs["t_damp"] = req.t_damp
        f.attrs["steps"] = out["steps"]
    tmp.replace(path)  # complete files only, even with two jobs storing at once
