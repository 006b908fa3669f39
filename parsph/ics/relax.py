"""Damped relaxation of a star before t = 0.

A stretched ball follows the Lane-Emden density only on average: the SPH
density of its particles is noisy and, near the surface and the centre, off
the analytic profile, so a star started from it rings. Relaxation lets the
star find the equilibrium SPH itself supports: the star is evolved alone with
the same kernel, neighbour number and gravity as the run, with a barotropic
P = K rho^(1 + 1/n) (entropy held at the Lane-Emden value, so the star can
neither heat nor cool while it settles), and every velocity is damped after
each step,

    v <- v exp(-dt / t_damp),

for a time t_relax. The relaxed positions start the run at rest, with
u_i = K rho_i^(1/n) / (gamma - 1) from the relaxed SPH densities rho_i, so
that P_i = K rho_i^(1 + 1/n) is exactly the pressure the star settled with.

The relaxed star is stored (``$PARSPH_CACHE/relaxed`` or
``~/.cache/parsph/relaxed``), one HDF5 file per relaxation scene (a hash of
its tables), and reused bit for bit: every rank of a job and every later run
reads the same particles, so results do not depend on the rank count.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

import h5py
import numpy as np

from parsph.ics.glass import cache_root

#: tables of the run that shape the equilibrium (the rest -- run, output,
#: checkpoint, eos -- is replaced or irrelevant)
KEPT_TABLES = ("domain", "hydro", "viscosity", "gravity", "units", "integrator")


def relaxation_scene(source: dict, initial: dict, K: float, n_index: float,
                     t_relax: float) -> dict:
    """The raw scene that relaxes one polytrope: the run's hydro, viscosity and
    gravity, a barotropic EOS with the Lane-Emden K, the unrelaxed polytrope."""
    raw = {t: copy.deepcopy(source[t]) for t in KEPT_TABLES if t in source}
    raw["run"] = {"name": "relax", "t_end": t_relax, "snapshots": False, "output_every": 0}
    raw["eos"] = {"kind": "polytropic", "K": K, "gamma": 1.0 + 1.0 / n_index}
    raw["initial"] = dict(initial, kind="polytrope", relax=0.0)
    raw.setdefault("domain", {}).pop("rebalance", None)
    # the damping acts on synchronised velocities after each step: global steps
    raw.get("integrator", {}).pop("block_levels", None)
    return raw


def relaxed_path(raw: dict, t_damp: float) -> Path:
    text = json.dumps({"scene": raw, "t_damp": t_damp}, sort_keys=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    return cache_root() / "relaxed" / f"polytrope_{raw['initial'].get('n', 'n')}_{digest}.h5"


def _say(text: str) -> None:
    from parsph.parallel.domain import world

    if world().Get_rank() == 0:
        print(text, file=sys.stderr, flush=True)


def run_relaxation(raw: dict, t_damp: float) -> dict:
    """Evolve the relaxation scene serially with damped velocities; returns the
    positions and SPH densities in particle-ID order and the history of the
    kinetic energy over |gravitational energy|."""
    import tempfile

    from mpi4py import MPI

    from parsph.engine import Simulation
    from parsph.scene import build_scene

    with tempfile.TemporaryDirectory() as tmp:
        sim = Simulation(build_scene(raw), comm=MPI.COMM_SELF, out_dir=tmp, quiet=True)
        sim.initialise()
        t_end = raw["run"]["t_end"]
        history = [(0.0, _virial_ratio(sim))]
        while sim.t < t_end * (1.0 - 1e-12):
            dt = sim.step()
            sim.store["vel"] *= math.exp(-dt / t_damp)
            history.append((sim.t, _virial_ratio(sim)))
        # one more force evaluation: the densities of the final positions
        sim.sort_and_build()
        sim.evaluate(sim.store["vel"], None)
        order = np.argsort(sim.store["id"], kind="stable")
        return {"pos": sim.store["pos"][order].copy(), "rho": sim.store["rho"][order].copy(),
                "history": np.array(history), "steps": sim.step_count}


def _virial_ratio(sim) -> float:
    """Kinetic energy over |potential energy|: how far from rest the star is."""
    s = sim.store
    ke = 0.5 * float(np.sum(s["mass"] * np.sum(s["vel"] ** 2, axis=1)))
    pe = 0.5 * float(np.sum(s["mass"] * s["phi"])) if "phi" in s else 0.0
    return ke / abs(pe) if pe else ke


def relaxed_polytrope(source: dict, initial: dict, K: float, n_index: float, t_relax: float,
                      t_damp: float) -> dict:
    """The stored relaxed star of this scene, relaxed first if not stored yet:
    ``pos`` and ``rho`` in particle-ID order."""
    raw = relaxation_scene(source, initial, K, n_index, t_relax)
    path = relaxed_path(raw, t_damp)
    if path.exists():
        with h5py.File(path, "r") as f:
            return {"pos": f["Coordinates"][...], "rho": f["Density"][...]}
    n = initial.get("n", "?")
    _say(f"relaxing a polytrope of {n} particles for t = {t_relax:.4g} "
         f"(damping time {t_damp:.4g}); stored in {path.parent} for the next runs ...")
    t0 = time.perf_counter()
    out = run_relaxation(raw, t_damp)
    hist = out["history"]
    _say(f"relaxed in {time.perf_counter() - t0:.1f} s, {out['steps']} steps: "
         f"E_kin/|E_grav| {hist[:, 1].max():.2e} at most, {hist[-1, 1]:.2e} at the end")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    with h5py.File(tmp, "w") as f:
        f["Coordinates"] = out["pos"]
        f["Density"] = out["rho"]
        f["VirialHistory"] = hist
        f.attrs["scene"] = json.dumps(raw, sort_keys=True)
        f.attrs["t_damp"] = t_damp
        f.attrs["steps"] = out["steps"]
    tmp.replace(path)  # complete files only, even with several ranks relaxing at once
    return {"pos": out["pos"], "rho": out["rho"]}
