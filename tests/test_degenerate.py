"""Degenerate inputs give finite results or a clear stop, never NaN or a hang:
a lone particle, two particles, coincident particles, a particle far away."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.errors import RunError
from parsph.scene import load_scene


def ball(n, sets=(), steps=5, tmp=None, edit=None):
    sim = Simulation(load_scene("sphere", [f"initial.n={n}", f"run.max_steps={steps}",
                                           "run.snapshots=false"] + list(sets)),
                     comm=MPI.COMM_SELF, out_dir=tmp, quiet=True)
    if edit is not None:
        edit(sim.store)
    return sim


def finite(sim):
    for f in ("pos", "vel", "acc", "h", "rho", "u"):
        assert np.all(np.isfinite(sim.store[f])), f


@pytest.mark.parametrize("formulation", ["thesis", "gradh"])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_few_particles(tmp_path, n, formulation):
    """Grad-h: fewer particles than the density relation needs have no root, and
    their kernels keep the set's size, as a lone particle's does."""
    sim = ball(n, [f"hydro.formulation={formulation}"], tmp=tmp_path)
    sim.run()
    finite(sim)
    if formulation == "gradh":
        assert np.all(sim.store["omega"] > 0)
        return
    assert sim.step_count >= 1 and np.all(sim.store["h"] > 0)
    if n == 2:  # h is half the separation (the only neighbour)
        d = np.linalg.norm(sim.store["pos"][0] - sim.store["pos"][1])
        assert np.allclose(sim.store["h"], 0.5 * d, rtol=0.5)


def test_too_few_neighbours_for_gradh_is_a_scene_error(tmp_path):
    """Below N_N ~ 10.7 (3D, cubic) a particle's own kernel outweighs m (eta/h)^3 at
    every h: the relation has no root, and the scene says so."""
    from parsph.errors import SceneError

    with pytest.raises(SceneError, match="use at least 11"):
        ball(10, ["hydro.formulation=gradh", "hydro.n_neigh=10"], tmp=tmp_path)
    ball(10, ["hydro.formulation=gradh", "hydro.n_neigh=11"], steps=2, tmp=tmp_path / "ok").run()


def test_coincident_particles(tmp_path):
    """60 particles on one point inside a ball: finite everywhere; the run either
    continues or stops with a diagnosis (pressure cannot part exactly coincident
    particles: grad W(0) = 0)."""
    def stack(store):
        store["pos"][:60] = store["pos"][0]

    sim = ball(2000, steps=5, tmp=tmp_path, edit=stack)
    try:
        sim.run()
    except RunError as exc:
        assert "time step collapsed" in str(exc) and "diagnostic snapshot" in str(exc)
    finite(sim)
    assert np.all(sim.store["h"] > 0)


def test_particle_far_outside(tmp_path):
    """One particle 10^6 radii away (so the key box is 10^6 times the ball): the rest
    evolve as with that particle only 10^3 away, to round-off."""
    def away(distance):
        def edit(store):
            store["pos"][0] = [distance, 0.0, 0.0]
            store["vel"][0] = 0.0
        return edit

    far = away(1e6)
    ref = ball(2000, steps=3, tmp=tmp_path / "ref", edit=away(1e3))
    ref.run()
    sim = ball(2000, steps=3, tmp=tmp_path / "far", edit=far)
    sim.run()
    finite(sim)
    i, j = np.argsort(sim.store["id"]), np.argsort(ref.store["id"])
    assert abs(sim.store["pos"][i[0], 0] - 1e6) < 1.0  # it drifts, it does not explode
    assert np.all(sim.store["h"] > 0)
    # the far particle's kernel reaches the ball (its h is huge) but with W = 0 beyond
    # q = 2, so the ball evolves as without it, up to the summation order
    assert np.allclose(sim.store["pos"][i[1:]], ref.store["pos"][j[1:]], rtol=0, atol=1e-10)


def test_absurd_lattice_is_a_scene_error():
    """initial.n counts points per axis: 64000 in 3D is a clear error, not a numpy crash."""
    from parsph.errors import SceneError

    with pytest.raises(SceneError, match="points per axis"):
        Simulation(load_scene("box", ["initial.n=64000"]), comm=MPI.COMM_SELF, quiet=True)


def test_coincident_particles_direct_gravity():
    """Kernel-softened direct gravity of two coincident particles (plus a third): finite
    (the branch-free kernel law divides by r = 0 in the pieces it does not use), and the
    twins pull nothing on each other."""
    from parsph.physics.gravity import KERNEL, direct_gravity

    pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    acc, phi = np.zeros((3, 3)), np.zeros(3)
    direct_gravity(pos, np.ones(3), np.full(3, 0.5), np.arange(3), KERNEL, 0.0, 1.0, acc, phi)
    assert np.all(np.isfinite(acc)) and np.all(np.isfinite(phi))
    assert np.allclose(acc[:, 0], [1.0, 1.0, -2.0], rtol=1e-14)  # Newtonian beyond 2 h_ij
    assert np.isclose(phi[0], -1.4 / 0.5 - 1.0, rtol=1e-14)  # phi~(0) = -7/5 of the twin
