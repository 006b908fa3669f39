"""The add-an-effect recipe of docs/effects.md, followed for a toy effect: a
uniform external field g, declared, registered, assembled, run and checked."""
from dataclasses import dataclass

import numpy as np
import pytest
from mpi4py import MPI
from numba import njit

from parsph.effects import Effect, register_effect, unregister_effect
from parsph.engine import Simulation
from parsph.params import param
from parsph.scene import load_scene


@njit(cache=True)
def add_uniform_field(acc, g):
    """Step 1: a pure kernel on arrays and scalars: a_i += g."""
    for t in range(acc.shape[0]):
        for k in range(3):
            acc[t, k] += g[k]


class UniformField(Effect):
    """Step 2: the effect. It adds into acc (shared by the engine after the last stage)."""

    name = "external.uniform_field"
    table = "uniform_field"
    reads = ()
    accumulates = ("acc",)

    @dataclass(frozen=True)
    class Params:  # step 3: its table
        g: tuple[float, float, float] = param((0.0, 0.0, -1.0), "field strength")

    def __init__(self, scene):
        self.scene = scene
        self.g = np.array(scene.extra["uniform_field"].g)

    def stages(self):
        return {"external": self.apply}

    def apply(self, ctx):
        add_uniform_field(ctx.out("acc"), self.g)  # the rows this evaluation updates


@pytest.fixture
def toy():
    register_effect(UniformField)
    yield
    unregister_effect("uniform_field")


def test_toy_effect_runs_and_is_exact(toy, tmp_path):
    """Step 4: a number. With pair forces summing to zero, the field changes the total
    momentum by exactly M g t (to round-off)."""
    scene = load_scene("sphere", ["run.max_steps=20", "run.snapshots=false",
                                  "uniform_field.g=[0.0, 0.5, -2.0]"])
    sim = Simulation(scene, comm=MPI.COMM_SELF, out_dir=tmp_path, quiet=True)
    assert "external.uniform_field" in sim.pipeline()["effects"]
    p0 = (sim.store["mass"][:, None] * sim.store["vel"]).sum(0)
    sim.run()
    p1 = (sim.store["mass"][:, None] * sim.store["vel"]).sum(0)
    expect = sim.store["mass"].sum() * np.array([0.0, 0.5, -2.0]) * sim.t
    assert np.allclose(p1 - p0, expect, rtol=1e-10, atol=1e-13)


def test_toy_table_is_documented_and_validated(toy):
    from parsph.docgen import scene_reference
    from parsph.errors import SceneError

    assert "## [uniform_field]" in scene_reference()
    with pytest.raises(SceneError, match="did you mean 'g'"):
        load_scene("sphere", ["uniform_field.gg=[0.0, 0.0, 1.0]"])


def test_unregistered_table_is_unknown():
    from parsph.errors import SceneError

    with pytest.raises(SceneError, match="unknown table"):
        load_scene("sphere", ["uniform_field.g=[0.0, 0.0, 1.0]"])
