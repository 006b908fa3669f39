"""Per-particle time steps and what block steps could save (parsph.analysis.timebins)."""
import numpy as np

from parsph.analysis.timebins import block_speedup, levels


def test_levels_and_speedup_of_a_known_set():
    dt = np.array([1.0, 1.0, 2.0, 4.0, 8.0, np.inf])
    assert levels(dt, 3).tolist() == [0, 0, 1, 2, 3, 3]
    # 2^3 dt_min: global 6 x 8 = 48 evaluations, blocks 8 + 8 + 4 + 2 + 1 + 1 = 24
    assert block_speedup(dt, 3) == 2.0
    assert block_speedup(np.full(7, 0.3), 5) == 1.0


def test_particle_steps_give_the_run_step(run):
    """The global step is the smallest per-particle step of every criterion."""
    sim = run("evrard", ["initial.n=1000", "run.max_steps=3", "run.output_every=0",
                         "run.snapshots=false"])
    crit = sim.particle_timesteps()
    assert {"force", "cooling"} <= set(crit) and any(k.startswith("gravity") for k in crit)
    assert all(v.shape == (sim.store.n,) and np.all(v > 0) for v in crit.values())
    sim.clock.dt_next = 0.0
    want = min(float(v.min()) for v in crit.values())
    assert sim.timestep() == min(want, sim.scene.integrator.dt_max or np.inf)
