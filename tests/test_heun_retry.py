"""A rejected Heun step leaves no trace: the retry's time-step criteria and its
result are those of a run that never took the rejected predictor."""
import numpy as np
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.scene import load_scene

SETS = ["initial.n=12", "run.snapshots=false", "run.output_every=0", "integrator.kind=heun"]


def started(sets):
    sim = Simulation(load_scene("sedov", SETS + sets), comm=MPI.COMM_SELF, quiet=True)
    sim.initialise()
    return sim


def criteria(sim):
    return {k: v.copy() for k, v in sim.particle_timesteps().items()}


def test_rejected_step_restores_the_time_step_criteria():
    """Sedov blast (12^3, viscosity on): a first step 20x the Courant limit is
    rejected. Before the fix the retry's Courant limit used the rejected
    predictor's sound speeds and mu_max: its min dt was 6.05e-4, the restored
    state's 9.57e-4 (max relative difference per particle 0.9996). Now every criterion of
    every particle equals the one before the step, bit for bit, and the retried
    step gives the same dt and particles as a run that never tried the long step."""
    sim, fresh = started([]), started([])
    before = criteria(sim)
    dt = 20.0 * sim.timestep()
    sim.sort_and_build()
    accepted, suggestion = sim.integrator.step(sim.stepping, dt)
    assert not accepted
    sim.clock.dt_next = suggestion
    after = criteria(sim)
    for name in before:
        finite = np.isfinite(before[name])
        diff = np.max(np.abs(after[name][finite] / before[name][finite] - 1), initial=0.0)
        print(f"{name}: min dt {after[name].min():.6e} after the rejection, "
              f"{before[name].min():.6e} before; max relative difference {diff:.3e}")
    for name in before:
        assert np.array_equal(after[name], before[name]), name
    fresh.clock.dt_next = suggestion
    assert sim.timestep() == fresh.timestep()
    for s in (sim, fresh):
        s.step()
    assert sim.clock.dt_history == fresh.clock.dt_history
    for k in ("pos", "vel", "u", "acc", "cs", "mumax"):
        assert np.array_equal(sim.store[k], fresh.store[k]), k
