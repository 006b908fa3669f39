"""Artificial conductivity (Price 2008): energy conserving pair by pair, heat
flowing from hot to cold across a pressure jump, nothing where the pressure
is uniform, and no cost in a scene that does not ask for it."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.errors import SceneError
from parsph.scene import load_scene


def first_du(sets, tmp):
    sim = Simulation(load_scene("sod", sets + ["run.snapshots=false"]), comm=MPI.COMM_SELF,
                     out_dir=tmp, quiet=True)
    sim.initialise()
    order = np.argsort(sim.store["id"])
    return sim, sim.store["du"][order], sim.store["pos"][order, 0], sim.store["mass"][order]


def test_heat_flows_hot_to_cold_and_energy_is_conserved(tmp_path):
    _, du0, x, m = first_du([], tmp_path / "a")
    sim, du1, _, _ = first_du(["conductivity.alpha_u=1"], tmp_path / "b")
    extra = du1 - du0
    # Sod: u = 2.5 on the left, 2.0 on the right, P jumps 1 -> 0.1 at x = 0
    assert abs(np.sum(m * extra)) < 1e-12 * np.sum(m * np.abs(extra))
    near = np.abs(x) < 0.05
    assert np.all(extra[near & (x < 0)] <= 0) and extra[near & (x < 0)].min() < 0
    assert np.all(extra[near & (x > 0)] >= 0) and extra[near & (x > 0)].max() > 0
    # away from the jump (and from the tube's open ends, where P falls), nothing changes
    assert np.all(extra[(np.abs(x) > 0.1) & (np.abs(x) < 0.9)] == 0)
    assert "conductivity.price" in sim.pipeline()["effects"]


def test_no_conduction_at_uniform_pressure(tmp_path):
    # a uniform tube (rho = P = 1 on both sides); at a contact discontinuity the SPH
    # density is smoothed, so P has a blip there, which the conductivity does act on
    sets = ["initial.p_right=1.0", "initial.rho_right=1.0", "initial.p_left=1.0",
            "initial.rho_left=1.0"]
    _, du0, x, _ = first_du(sets, tmp_path / "a")
    _, du1, _, _ = first_du(sets + ["conductivity.alpha_u=1"], tmp_path / "b")
    inner = np.abs(x) < 0.9  # the open ends at +-1 have a pressure drop of their own
    assert np.array_equal(du0[inner], du1[inner])


def test_conductivity_needs_an_energy_equation():
    with pytest.raises(SceneError, match="energy equation"):
        load_scene("sod", ["eos.kind=isothermal", "conductivity.alpha_u=1"])


def test_off_by_default_and_free(tmp_path):
    sim = Simulation(load_scene("sod"), comm=MPI.COMM_SELF, out_dir=tmp_path, quiet=True)
    p = sim.pipeline()
    assert "conductivity.price" not in p["effects"] and "conductivity" not in sim.ctx.pair_terms
    assert all(", u" not in x for x in p["exchanged"])
    on = Simulation(load_scene("sod", ["conductivity.alpha_u=1"]), comm=MPI.COMM_SELF,
                    out_dir=tmp_path / "on", quiet=True).pipeline()
    assert "density ghosts: pos, mass, h, vel, u" in on["exchanged"]
    assert "P" in " ".join(on["exchanged"])  # the pressure travels again before the force
    assert on["fields"] == p["fields"]  # no field of its own
