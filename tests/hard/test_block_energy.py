"""Energy with block time steps against global steps at the same step factors,
through a blast and through the Evrard bounce (docs/performance.md, "Block time
steps", has the 32^3 and 10,000-particle figures).

Evrard runs here with direct gravity and a fixed Plummer softening, where
E_tot = kinetic + thermal + Omega is exactly what the equations conserve. Before
the measured drift rates and the neighbour-criterion limit
(parsph/integrate/block.py), the block-step errors below were: Sedov 1.8e-3 (10x
global steps), Evrard 2.0e-3 at the bounce and 1.6e-3 at t = 3 (19x), converging
at order 1.7."""
import math

import numpy as np
import pytest

from parsph.scene import load_scene

pytestmark = pytest.mark.hard

EVRARD = ["initial.n=1000", "gravity.method=direct", "gravity.softening=plummer",
          "gravity.epsilon=0.02", "run.t_end=3"]


def energy_errors(name, sets, tmp_path):
    """|E_tot / E_tot(0) - 1| after every step (every cycle with block steps)."""
    from mpi4py import MPI

    from parsph.prepare import simulation

    scene = load_scene(name, sets + ["run.snapshots=false", "run.output_every=0"])
    simulation(scene, comm=MPI.COMM_SELF, out_dir=tmp_path, quiet=True).run()
    d = np.genfromtxt(tmp_path / "diagnostics.csv", delimiter=",", names=True)
    return np.abs(d["E_tot"] / d["E_tot"][0] - 1.0)


def factors(c: float) -> list[str]:
    return [f"integrator.courant={c}", f"integrator.force_factor={c}"]


def test_sedov_energy_within_global_steps(tmp_path):
    """Sedov, 20^3 to t = 0.05, five levels, block_ratio 4. Measured |dE/E|:
    1.7e-4 global, 9.1e-5 block."""
    sets = ["initial.n=20", "run.t_end=0.05"]
    glob = energy_errors("sedov", sets, tmp_path / "global")[-1]
    block = energy_errors("sedov", sets + ["integrator.block_levels=5"], tmp_path / "block")[-1]
    assert block < 2.0 * glob, (block, glob)


def test_evrard_bounce_energy_and_order(tmp_path):
    """Evrard through the bounce (1,000 particles, four levels). Measured largest
    |dE/E| over the run (at the bounce, t = 1), global steps 2.9e-4 and 6.7e-5 at
    step factors 0.3 and 0.15; block steps 1.5e-3 and 3.4e-4 (order 2.2); with
    block_contrast 2, 7.4e-4 at 0.3. At t = 3 (factors 0.3): global 8.2e-5,
    contrast 2 3.9e-5."""
    peak, end = {}, {}
    runs = [(c, lv, 3.0) for c in (0.3, 0.15) for lv in (0, 4)] + [(0.3, 4, 2.0)]
    for c, levels, contrast in runs:
        err = energy_errors("evrard", EVRARD + factors(c) + [
            f"integrator.block_levels={levels}", f"integrator.block_contrast={contrast}"],
            tmp_path / f"{c}_{levels}_{contrast}")
        peak[c, levels, contrast], end[c, levels, contrast] = err.max(), err[-1]
    order = math.log2(peak[0.3, 4, 3.0] / peak[0.15, 4, 3.0])
    assert order > 1.8, (order, peak)
    for c in (0.3, 0.15):
        assert peak[c, 4, 3.0] < 6.0 * peak[c, 0, 3.0], (c, peak)
    assert peak[0.3, 4, 2.0] < min(3.0 * peak[0.3, 0, 3.0], 0.6 * peak[0.3, 4, 3.0]), peak
    assert end[0.3, 4, 2.0] < 2.0 * end[0.3, 0, 3.0], end


def test_drift_misses_the_evaluated_density_at_second_order(tmp_path, monkeypatch):
    """Inactive particles drift rho and h between their evaluations; at a step's
    end the evaluation gives the true ones. With the continuity equation as the
    rate, the misses fell only 2.0x when the step factors halved (first order: the
    SPH density with the k-th-neighbour h does not follow it exactly); at the rates
    the particle's last step measured they fall 2.8x (Evrard, 1,000 particles
    through the bounce, mean |ln rho| + |ln h| 3.7e-3 and 1.3e-3)."""
    from parsph.integrate.block import BlockLeapfrog

    measure = BlockLeapfrog._measure_drift

    def misses(c, measured):
        got = []

        def record(self, s, active, drifted, tick):
            got.append(np.abs(np.log(s["rho"][active] / drifted[0])) +
                       np.abs(np.log(s["h"][active] / drifted[1])))
            if measured:
                measure(self, s, active, drifted, tick)

        monkeypatch.setattr(BlockLeapfrog, "_measure_drift", record)
        energy_errors("evrard", ["initial.n=1000", "run.t_end=1.5", "integrator.block_levels=3"]
                      + factors(c), tmp_path / f"{c}_{measured}")
        return float(np.mean(np.concatenate(got)))

    rates = {c: misses(c, True) for c in (0.3, 0.15)}
    continuity = {c: misses(c, False) for c in (0.3, 0.15)}
    assert rates[0.3] / rates[0.15] > 2.5, rates
    assert continuity[0.3] / continuity[0.15] < 2.3, continuity
    assert rates[0.15] < 0.7 * continuity[0.15], (rates, continuity)
