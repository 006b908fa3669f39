"""Softened gravity: the tree with Plummer softening against direct summation,
and the kernel-softening law of each kernel against the mass it encloses."""
import math

import numpy as np
import pytest

from parsph.physics.gravity import (GEOMETRIC, KERNEL, PLUMMER, direct_gravity, node_moments,
                                    tree_gravity)
from parsph.tree import build_tree, morton_keys, sort_order
from parsph.tree.groups import ALL_ROWS, GROUP_SIZE, walk_groups
from parsph.tree.octree import node_hboxes


def key_ordered(pos):
    lo = pos.min(axis=0)
    keys = morton_keys(pos, lo, float(np.max(pos.max(axis=0) - lo)) * 1.0001)
    order = sort_order(keys, np.arange(pos.shape[0]))
    return pos[order], keys[order]


def tree_forces(pos, keys, mass, hg, soft, eps, theta):
    """Accelerations of every particle from a serial tree walk (quadrupoles on)."""
    n = pos.shape[0]
    t = build_tree(keys, pos, 8)
    hlo, hhi = node_hboxes(t.start, t.end, t.next, t.leaf, pos, hg)
    M, com, Q, size = node_moments(t.start, t.end, t.next, t.leaf, t.box_lo, t.box_hi, pos, mass)
    groups = walk_groups(t.leaf, t.start, t.end, t.next, 0, n, GROUP_SIZE)
    acc, phi, inter = np.zeros((n, 3)), np.zeros(n), np.zeros(n, np.int64)
    tree_gravity(pos, mass, hg, groups, t.start, t.end, t.next, t.leaf,
                 np.zeros(t.n_nodes, np.bool_), hlo, hhi, M, com, Q, size, theta, GEOMETRIC, 0.0,
                 np.zeros(n), True, soft, eps, 1.0, acc, phi, inter, ALL_ROWS)
    return acc, phi


def direct_forces(pos, mass, hg, soft, eps):
    n = pos.shape[0]
    acc, phi = np.zeros((n, 3)), np.zeros(n)
    direct_gravity(pos, mass, hg, np.arange(n), soft, eps, 1.0, acc, phi)
    return acc, phi


def rms_error(a, ref):
    return math.sqrt(np.mean(np.sum((a - ref) ** 2, axis=1) / np.sum(ref**2, axis=1)))


@pytest.mark.parametrize("distance", [3.0, 10.0])
def test_plummer_node_pulls_as_its_particles_do(distance):
    """A compact clump (size 0.1 eps, one accepted node) at 3 and 10 eps from a
    light probe: the unsoftened multipole pulled the probe 17% and 1.5% too hard,
    (1 + eps^2/d^2)^1.5 - 1, and the clump's own particles (all within 0.2 eps of
    each other) as point masses; the softened expansion agrees with direct
    summation to the clump's next order, (0.05 / 3)^2 ~ 3e-4 at most."""
    eps = 1.0
    rng = np.random.default_rng(5)
    clump = rng.uniform(-0.05, 0.05, size=(100, 3))
    pos, keys = key_ordered(np.vstack([clump, [[distance, 0.0, 0.0]]]))
    mass = np.where(pos[:, 0] > 1.0, 1e-6, 0.01)
    hg = np.zeros(101)
    a_tree, phi_tree = tree_forces(pos, keys, mass, hg, PLUMMER, eps, 0.5)
    a_ref, phi_ref = direct_forces(pos, mass, hg, PLUMMER, eps)
    err = np.linalg.norm(a_tree - a_ref, axis=1) / np.linalg.norm(a_ref, axis=1)
    probe = int(np.argmax(pos[:, 0]))
    excess = np.linalg.norm(a_tree[probe]) / np.linalg.norm(a_ref[probe]) - 1
    print(f"d = {distance} eps: probe pulled {excess:.3e} too hard; max relative force "
          f"error {err.max():.3e}, potential {np.max(np.abs(phi_tree / phi_ref - 1)):.3e}")
    assert abs(excess) < 1e-4
    assert err.max() < 1e-3
    assert np.max(np.abs(phi_tree / phi_ref - 1)) < 1e-3


def plummer_sphere(n, seed):
    rng = np.random.default_rng(seed)
    r = 1.0 / np.sqrt(rng.uniform(1e-3, 1.0, n) ** (-2.0 / 3.0) - 1.0)
    v = rng.normal(size=(n, 3))
    return r[:, None] * v / np.linalg.norm(v, axis=1)[:, None]


def test_plummer_softened_tree_is_as_accurate_as_kernel_softening():
    """4000 particles of a Plummer sphere (scale radius 1), epsilon up to half the
    scale radius: the tree's rms relative force error against direct summation
    stays at the level of the kernel softening's (h = epsilon) at the same theta.
    Measured over theta = 0.8 ... 0.3 and eps = 0.05 ... 0.5: Plummer with the
    unsoftened multipoles 1.2e-2 ... 0.45; softened 4.1e-5 ... 1.8e-3, kernel
    3.0e-5 ... 1.7e-3, at most 1.84x the kernel's (eps = 0.5, where the kernel
    opens every node within 2h = 1, the inner half of the mass, which the Plummer
    walk, without an overlap reach, takes as multipoles); the bound is 2.5x."""
    pos, keys = key_ordered(plummer_sphere(4000, 2))
    mass = np.full(4000, 1.0 / 4000)
    zero = np.zeros(4000)
    for eps in (0.05, 0.2, 0.5):
        a_ref, phi_ref = direct_forces(pos, mass, zero, PLUMMER, eps)
        k_ref, _ = direct_forces(pos, mass, np.full(4000, eps), KERNEL, 0.0)
        errors = []
        for theta in (0.8, 0.5, 0.3):
            a, phi = tree_forces(pos, keys, mass, zero, PLUMMER, eps, theta)
            k, _ = tree_forces(pos, keys, mass, np.full(4000, eps), KERNEL, 0.0, theta)
            e_p, e_k = rms_error(a, a_ref), rms_error(k, k_ref)
            print(f"eps {eps} theta {theta}: plummer {e_p:.3e} (phi "
                  f"{np.max(np.abs(phi / phi_ref - 1)):.2e}), kernel {e_k:.3e}")
            assert e_p < 2.5 * e_k
            assert np.max(np.abs(phi / phi_ref - 1)) < 1e-2
            errors.append(e_p)
        assert errors[1] < 5e-3 and errors[0] > errors[1] > errors[2], errors


def gaussian_enclosed(r, h):
    """Mass fraction of the truncated, renormalised Gaussian kernel of width h
    inside r, by quadrature of the kernel as implemented."""
    from scipy.integrate import quad

    from parsph.kernels import GAUSSIAN, kernel_norm, kernel_w
    if r >= 3 * h:
        return 1.0
    norm = kernel_norm(GAUSSIAN, 3)
    return quad(lambda s: 4 * math.pi * s * s * kernel_w(s, h, 3, norm, GAUSSIAN), 0.0,
                min(r, 3 * h), epsabs=0.0, epsrel=1e-13)[0]


def gaussian_scene(method):
    from parsph.scene import build_scene
    return build_scene({
        "run": {"name": "g", "t_end": 1.0, "snapshots": False}, "domain": {"dim": 3},
        "initial": {"kind": "random_sphere", "n": 400, "seed": 3},
        "hydro": {"kernel": "gaussian"}, "eos": {"kind": "isothermal"},
        "gravity": {"softening": "kernel", "method": method}})


def test_gaussian_kernel_softening_pulls_with_the_gaussian_mass():
    """Gaussian kernel, kernel softening: each pair pulls with the mass of the
    Gaussian of width h_ij = (h_i + h_j) / 2 (the density kernel) enclosed within
    r_ij, G m M(<r) / r^2. Direct summation meets the reference to rounding (rms
    2.8e-16 measured, bound 1e-12); before the fix it used the M4 law at the
    Gaussian h, rms 6.8e-2. The tree meets it to its multipole error (measured
    1.4e-5, bound 1e-3; before, 6.8e-2)."""
    from mpi4py import MPI

    from parsph.engine import Simulation
    sims = {}
    for method in ("direct", "tree"):
        sim = Simulation(gaussian_scene(method), comm=MPI.COMM_SELF, quiet=True)
        sim.sort_and_build()
        sim.evaluate(sim.store["vel"], None)
        sims[method] = sim
    from scipy.special import gammainc
    s = sims["direct"].store
    pos, mass, h = s["pos"], s["mass"], s["h"]
    d = pos[:, None, :] - pos[None, :, :]
    r = np.sqrt(np.sum(d * d, axis=2)) + np.eye(s.n)
    q2 = np.minimum((r / (0.5 * (h[:, None] + h[None, :]))) ** 2, 9.0)
    # M(<r) of the truncated Gaussian, P(3/2, q^2) / P(3/2, 9) (the law's test below
    # checks this against quadrature of the kernel)
    pull = mass[None, :] * gammainc(1.5, q2) / gammainc(1.5, 9.0) / r**3 * (1 - np.eye(s.n))
    ref = -np.einsum("ij,ijk->ik", pull, d)
    e_direct = rms_error(s["agrav"], ref)
    e_tree = rms_error(sims["tree"].store["agrav"], ref)
    print(f"Gaussian kernel softening against the enclosed mass: direct {e_direct:.3e}, "
          f"tree {e_tree:.3e}")
    assert e_direct < 1e-12
    assert e_tree < 1e-3


def test_gaussian_softening_law_encloses_the_kernel_mass():
    """The law of one unit Gaussian of width h: dphi/dr = M(<r) / r^2 for the mass
    of the kernel as implemented (quadrature, rel 1e-10: the closed form is good to
    2e-12 at q = 0.01 and the quadrature to 1e-13), Newtonian from 3h, continuous
    where the series meets the closed form (q = 0.1) and at the cut, and the force
    is the potential's derivative (central differences, rel 1e-7)."""
    from parsph.physics.gravity import GAUSS_H, GAUSS_KERNEL, softened
    h = 0.7
    law = lambda r: softened(r, GAUSS_H * h, GAUSS_KERNEL, 0.0)  # noqa: E731
    for q in (0.01, 0.05, 0.099, 0.101, 0.3, 1.0, 1.7, 2.5, 2.99):
        r = q * h
        assert law(r)[0] * r == pytest.approx(gaussian_enclosed(r, h) / r**2, rel=1e-10), q
    for r in (3 * h, 3.5 * h, 10 * h):
        assert law(r)[0] == pytest.approx(1 / r**3, rel=1e-14)
        assert law(r)[1] == pytest.approx(-1 / r, rel=1e-14)
    for r0 in (0.1 * h, 3 * h):
        lo, hi = law(r0 * (1 - 1e-12)), law(r0 * (1 + 1e-12))
        assert lo[0] == pytest.approx(hi[0], rel=1e-10) and lo[1] == pytest.approx(hi[1], rel=1e-10)
    from scipy.special import gammainc
    p9 = gammainc(1.5, 9.0)
    fr0, phi0 = law(0.0)
    assert fr0 == pytest.approx(4 / (3 * math.sqrt(math.pi) * p9 * h**3), rel=1e-14)
    assert phi0 == pytest.approx(-2 * (1 - math.exp(-9)) / (math.sqrt(math.pi) * p9 * h), rel=1e-14)
    for r in np.linspace(0.05, 3.3, 40) * h:
        d = 1e-6 * h
        assert law(r)[0] * r == pytest.approx((law(r + d)[1] - law(r - d)[1]) / (2 * d), rel=1e-7)


def test_far_pairs_take_the_kernel_laws_newtonian_bits():
    """The group sums pull particles beyond every lane's kernel overlap with the
    Newtonian law alone: the same bits as the kernel law there, down to the walk's
    margin above r = h_i + h_j."""
    from numba import njit

    from parsph.physics.gravity_laws import kernel_pair_field, newton_pair_field

    kernel, newton = njit(kernel_pair_field.py_func), njit(newton_pair_field.py_func)
    rng = np.random.default_rng(4)
    for _ in range(2000):
        hi, hj, mj = rng.uniform(0.01, 1.0, 3)
        d = rng.normal(size=3)
        d *= (hi + hj) * rng.choice([1.0 + 2e-9, 1.001, 3.0, 1e3]) / np.linalg.norm(d)
        want = kernel(d[0], d[1], d[2], hi, hj, mj, 0.7)
        assert newton(d[0], d[1], d[2], mj, 0.7) == want
