"""Velocity reconstruction in the viscosity ([viscosity] reconstruct = true):
the corrected gradient is exact for a linear field, a linear compression gets
(almost) no viscosity while the plain Monaghan-Gingold term heats it, a pair
across a jump keeps its full v_ij, the pair term is symmetric, and a scene
that does not ask for it has no gradient field and no gradient argument."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.physics.viscosity import reconstructed_vdotr
from parsph.scene import load_scene

A = np.array([[-0.7, 0.2, 0.1], [0.3, -1.1, -0.4], [0.05, 0.6, -0.9]])  # a linear field v = A x
BALL = ["initial.n=2000", "run.snapshots=false", "conductivity=off"]


def first_evaluation(sets, vel, tmp):
    """The noh ball (a rotated cubic lattice) after one force evaluation with v = vel(x)."""
    sim = Simulation(load_scene("noh", BALL + sets), comm=MPI.COMM_SELF, out_dir=tmp, quiet=True)
    sim.store["vel"] = vel(sim.store["pos"])
    sim.initialise()
    return sim


def test_gradient_is_exact_for_a_linear_field(tmp_path):
    sim = first_evaluation(["viscosity.reconstruct=true"], lambda x: x @ A.T, tmp_path)
    g = sim.store["gradv"]
    # every particle, the surface ones too: the matrix correction removes the
    # missing-neighbour error of the plain SPH gradient
    assert np.max(np.abs(g - A)) < 1e-10
    assert any("gradv" in x for x in sim.pipeline()["exchanged"])  # refreshed on the ghosts


def test_gradient_in_one_dimension(tmp_path):
    sim = Simulation(load_scene("sod", ["viscosity.reconstruct=true", "run.snapshots=false"]),
                     comm=MPI.COMM_SELF, out_dir=tmp_path, quiet=True)
    sim.store["vel"][:, 0] = 0.3 * sim.store["pos"][:, 0] - 0.1
    sim.initialise()
    g = sim.store["gradv"]
    inner = np.abs(sim.store["pos"][:, 0]) < 0.9  # the tube is periodic: v jumps at the ends
    assert inner.sum() > 0.9 * inner.size
    assert np.max(np.abs(g[inner, 0, 0] - 0.3)) < 1e-10
    assert np.all(g[:, 1:, :] == 0) and np.all(g[:, :, 1:] == 0)


def test_linear_compression_is_not_heated(tmp_path):
    """v = A x compresses everywhere. Plain viscosity heats it; with the reconstruction
    the interior gets no viscosity at all, and only the surface, where h grows and
    neighbours come closer than eta_crit h_ij, keeps a damped remainder."""
    sets = {"plain": ["viscosity.reconstruct=false"], "recon": ["viscosity.reconstruct=true"],
            "none": ["viscosity=off"]}
    runs = {k: first_evaluation(s, lambda x: x @ A.T, tmp_path / k) for k, s in sets.items()}
    none = runs["none"].store["du"]
    heat, inner_heat, inner_mu = {}, {}, {}
    for k in ("plain", "recon"):
        s = runs[k].store
        inner = np.linalg.norm(s["pos"], axis=1) < 0.6
        extra = s["mass"] * (s["du"] - none)
        heat[k], inner_heat[k] = extra.sum(), extra[inner].sum()
        inner_mu[k] = s["mumax"][inner].max()
    assert heat["plain"] > 0 and inner_heat["plain"] > 0
    # measured: interior 2e-20 of 0.046 and max|mu| 1.6e-16 of 0.19; whole ball 0.0175
    assert abs(inner_heat["recon"]) < 1e-12 * inner_heat["plain"]
    assert inner_mu["recon"] < 1e-12 * inner_mu["plain"]
    assert 0 <= heat["recon"] < 0.03 * heat["plain"]


def test_pair_limiter():
    g = np.zeros((2, 3, 3))
    d = (0.3, -0.2, 0.1)
    vdotr = -0.05
    eta_crit = 0.875
    r = float(np.linalg.norm(d))
    far = r / 1.2  # h_ij with r / h_ij = 1.2 > eta_crit: no close-pair damping
    # a linear field: both projected slopes equal v_ij . x_ij -> no viscosity
    grad = vdotr / r**2 * np.eye(3)
    g[0] = g[1] = grad
    assert abs(reconstructed_vdotr(g, 0, 1, *d, vdotr, r, far, eta_crit)) < 1e-17
    # one side of a jump is uniform: the pair keeps its v_ij
    g[1] = 0.0
    assert reconstructed_vdotr(g, 0, 1, *d, vdotr, r, far, eta_crit) == vdotr
    # slopes of opposite sign (an extremum): no reconstruction either
    g[1] = -grad
    assert reconstructed_vdotr(g, 0, 1, *d, vdotr, r, far, eta_crit) == vdotr
    # unequal slopes of one sign: v_ij . x_ij minus their harmonic mean, the same
    # bits for (i, j) and (j, i)
    g[1] = 3.0 * grad
    got = reconstructed_vdotr(g, 0, 1, *d, vdotr, r, far, eta_crit)
    assert got == pytest.approx(vdotr - 2 * vdotr * 3 * vdotr / (4 * vdotr), rel=1e-12)
    back = reconstructed_vdotr(g, 1, 0, *(-x for x in d), vdotr, r, far, eta_crit)
    assert got == back
    # a close pair (r / h_ij = 0.5): damped towards the plain v_ij
    g[1] = grad
    close = reconstructed_vdotr(g, 0, 1, *d, vdotr, r, r / 0.5, eta_crit)
    damping = np.exp(-((0.5 - eta_crit) / 0.2) ** 2)
    assert close == pytest.approx(vdotr * (1 - damping), rel=1e-12)


def test_off_by_default_and_free(tmp_path):
    sim = Simulation(load_scene("sod"), comm=MPI.COMM_SELF, out_dir=tmp_path, quiet=True)
    p = sim.pipeline()
    assert "gradv" not in sim.store and sim.ctx.pair_terms["viscosity"].eta_crit is None
    assert not any("gradv" in x for x in p["exchanged"])
    on = Simulation(load_scene("sod", ["viscosity.reconstruct=true"]), comm=MPI.COMM_SELF,
                    out_dir=tmp_path / "on", quiet=True)
    term = on.ctx.pair_terms["viscosity"]
    assert "gradv" in on.store and "gradv" in term.neighbour_reads
    # eta_crit: the mean spacing in units of h, 2 (2 / N_N) in 1D with the cubic spline
    assert term.eta_crit == pytest.approx(2 * 2 / on.scene.n_neigh, rel=1e-12)
    assert "refresh: rho, gradv, cs, prho2" in on.pipeline()["exchanged"]
