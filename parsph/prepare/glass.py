"""Making a glass: random points in the periodic unit cube repel each other
through SPH pressure (isothermal gas, no viscosity) while every velocity is
halved after each step, until ten steps improve the rms density deviation by
less than 1%. One collective run on the job's ranks; rank 0 stores it."""
from __future__ import annotations

import numpy as np

from parsph.ics.glass import GlassRequest, write_glass
from parsph.parallel import Domain
from parsph.prepare.collective import Progress, by_id, canonical, say, scratch_folder, store_once

#: velocity factor applied after each relaxation step
DAMPING = 0.5


def glass_scene(n: int, n_neigh: int, seed: int) -> dict:
    """The raw scene whose damped run is the glass."""
    return {"run": {"name": "glass", "t_end": 1e9, "snapshots": False, "output_every": 0},
            "domain": {"dim": 3, "periodic": [True] * 3},
            "initial": {"kind": "random_box", "n": n, "seed": seed},
            "hydro": {"n_neigh": n_neigh}, "eos": {"kind": "isothermal", "cs": 1.0}}


def density_noise(domain: Domain, rho: np.ndarray) -> float:
    """rms deviation over mean of the SPH density (the same bits on every rank count)."""
    rho = canonical(domain, rho)
    return float(np.std(rho) / np.mean(rho))


def relax(n: int, n_neigh: int = 50, seed: int = 1, max_steps: int = 300,
          tolerance: float = 0.01, comm=None) -> tuple[np.ndarray | None, list[float], float]:
    """Positions of a relaxed n-particle glass in [0, 1)^3 in particle-ID order
    (on rank 0; None elsewhere), the density noise after each step (stops when
    10 steps improve it by less than ``tolerance``) and the seconds of the step
    loop (without the set-up and first evaluation, which may compile kernels).
    Collective over ``comm``."""
    from parsph.engine import Simulation
    from parsph.scene import build_scene

    domain = Domain(comm)  # its own: the run's exchange accounting stays the run's
    with scratch_folder(domain) as tmp:
        sim = Simulation(build_scene(glass_scene(n, n_neigh, seed)), comm=comm, out_dir=tmp,
                         quiet=True)
        sim.initialise()
        noise = [density_noise(domain, sim.store["rho"])]
        progress = Progress(domain)
        for _ in range(max_steps):
            sim.step()
            sim.store["vel"] *= DAMPING
            noise.append(density_noise(domain, sim.store["rho"]))
            progress.tick(lambda: f"step {len(noise) - 1}, density noise {noise[-1]:.3g}")
            if len(noise) > 10 and noise[-11] - noise[-1] < tolerance * noise[-11]:
                break
        loop_seconds = progress.elapsed
        out = by_id(sim, ("pos",))
    return (out["pos"] if out else None), noise, loop_seconds


def make_glass(req: GlassRequest, comm=None) -> None:
    """Relax the requested glass on the ranks of ``comm`` and store it once."""
    domain = Domain(comm)
    say(domain, f"relaxing {req.describe()} on {domain.size} rank(s); stored in "
                f"{req.path.parent} for the next runs ...")
    progress = Progress(domain)
    pos, noise, loop = relax(req.n, req.n_neigh, req.seed, comm=comm)
    store_once(domain, req.path, lambda: write_glass(req.path, pos, noise))
    say(domain, f"glass relaxed in {progress.elapsed:.1f} s ({loop:.1f} s in {len(noise) - 1} "
                f"steps): density noise {noise[0]:.3g} -> {noise[-1]:.3g}")
