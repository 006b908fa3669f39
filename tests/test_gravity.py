"""Self-gravity: tree against direct summation, the softening law, and the
gravitating scenes (Evrard collapse, Plummer sphere, static polytrope)."""
import math
import os

import numpy as np
import pytest
from mpi4py import MPI

from parsph.analysis.errors import lagrangian_radii, read_diagnostics, relative_drift, \
    rms_relative_error
from parsph.engine import Simulation
from parsph.physics.gravity import KERNEL, NONE, PLUMMER, direct_gravity, softened
from parsph.scene import build_scene, load_scene

UNIFORM = {"run": {"name": "uniform", "t_end": 1.0, "snapshots": False}, "domain": {"dim": 3},
           "initial": {"kind": "random_sphere", "n": 10000, "seed": 3},
           "gravity": {"softening": "kernel", "n_neigh": 50}}


def forces(scene):
    sim = Simulation(scene, comm=MPI.COMM_SELF, quiet=True)
    sim.sort_and_build()
    sim.evaluate(sim.store["vel"], None)
    return sim


def direct(sim):
    s = sim.store
    a, phi = np.zeros((s.n, 3)), np.zeros(s.n)
    direct_gravity(s["pos"], s["mass"], s["h"], np.arange(s.n), KERNEL, 0.0, 1.0, a, phi)
    return a, phi


def with_gravity(raw, **kw):
    raw = {k: dict(v) for k, v in raw.items()}
    raw["gravity"].update(kw)
    return build_scene(raw)


@pytest.mark.parametrize("model", ["uniform", "plummer"])
def test_tree_forces_against_direct_summation(model):
    """10^4 particles: rms relative force error below 5e-3 at theta = 0.5 with
    quadrupoles, falling monotonically as theta shrinks (measured: uniform
    1.1e-3 ... 4e-5, Plummer 1.9e-3 at 0.8, 3.5e-4 at 0.5, 5e-5 at 0.3)."""
    raw = UNIFORM if model == "uniform" else load_scene(
        "plummer", ["initial.n=10000", "run.snapshots=false"]).source
    a_ref, phi_ref = direct(forces(with_gravity(raw)))
    errors = []
    for theta in (0.8, 0.6, 0.5, 0.4, 0.3):
        sim = forces(with_gravity(raw, theta=theta))
        errors.append(rms_relative_error(sim.store["agrav"], a_ref))
        if theta == 0.5:
            assert errors[-1] < 5e-3, errors
            assert np.max(np.abs(sim.store["phi"] / phi_ref - 1)) < 5e-3
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    # quadrupoles pay for themselves; the relative criterion meets the same bound
    mono = forces(with_gravity(raw, theta=0.5, quadrupole=False))
    assert rms_relative_error(mono.store["agrav"], a_ref) > errors[2]
    rel = forces(with_gravity(raw, criterion="relative", alpha=0.0025))
    assert rms_relative_error(rel.store["agrav"], a_ref) < 5e-3


@pytest.mark.parametrize("size", [8, 16])
def test_gravity_only_trees_take_the_gravity_leaf_size(size):
    """Without [hydro] the tree's leaves hold up to gravity.leaf_size particles, and the
    forces meet the same bound either way (measured rms 2.1e-4 and 2.1e-4 at theta
    0.5)."""
    scene = with_gravity(UNIFORM, leaf_size=size, theta=0.5)
    assert scene.leaf_size == size
    sim = forces(scene)
    t = sim.ctx.forest
    assert (t.end - t.start)[t.leaf].max() == size
    a_ref, _ = direct(sim)
    assert rms_relative_error(sim.store["agrav"], a_ref) < 5e-4


def test_hydro_scenes_keep_the_hydro_leaf_size():
    assert load_scene("evrard", ["hydro.leaf_size=5", "gravity.leaf_size=20"]).leaf_size == 5
    assert load_scene("plummer", []).leaf_size == 16


def test_direct_summation_conserves_momentum():
    sim = forces(with_gravity(UNIFORM, method="direct"))
    m, a = sim.store["mass"], sim.store["agrav"]
    total = np.abs(np.sum(m[:, None] * a, axis=0))
    assert np.all(total < 1e-10 * np.sum(m * np.linalg.norm(a, axis=1)))


def test_kernel_softening_law():
    h = 0.7
    # continuous at r = 2h and r = h, Newtonian beyond 2h, finite at 0
    for r0 in (h, 2 * h):
        lo, hi = softened(r0 * (1 - 1e-12), h, KERNEL, 0.0), softened(r0 * (1 + 1e-12), h, KERNEL, 0.0)
        assert lo[0] == pytest.approx(hi[0], rel=1e-9) and lo[1] == pytest.approx(hi[1], rel=1e-9)
    for r in (2 * h, 2.5 * h, 10 * h):
        fr, phi = softened(r, h, KERNEL, 0.0)
        assert fr == pytest.approx(1 / r**3, rel=1e-12) and phi == pytest.approx(-1 / r, rel=1e-12)
    fr0, phi0 = softened(0.0, h, KERNEL, 0.0)
    assert fr0 == pytest.approx(4 / 3 / h**3) and phi0 == pytest.approx(-1.4 / h)
    # the force is the derivative of the potential
    for r in np.linspace(0.05, 2.5, 40) * h:
        eps = 1e-6 * h
        dphi = (softened(r + eps, h, KERNEL, 0.0)[1] - softened(r - eps, h, KERNEL, 0.0)[1]) / (2 * eps)
        assert softened(r, h, KERNEL, 0.0)[0] * r == pytest.approx(dphi, rel=1e-6)
    # and equals the enclosed kernel mass: M(<r) / r^2 with M from the M4 density
    from scipy.integrate import quad

    from parsph.kernels import CUBIC, kernel_norm, kernel_w
    for r in (0.3 * h, 1.2 * h, 1.9 * h):
        m_in = quad(lambda s: 4 * math.pi * s * s * kernel_w(s, h, 3, kernel_norm(CUBIC, 3), CUBIC), 0, r)[0]
        assert softened(r, h, KERNEL, 0.0)[0] * r == pytest.approx(m_in / r**2, rel=1e-8)
    assert softened(1.0, 1.0, PLUMMER, 0.5)[1] == pytest.approx(-1 / math.sqrt(1.25))
    assert softened(2.0, 1.0, NONE, 0.0)[0] == pytest.approx(1 / 8)


def test_coincident_particles_have_finite_forces():
    raw = {"run": {"name": "two", "t_end": 1.0, "snapshots": False}, "domain": {"dim": 3},
           "initial": {"kind": "random_sphere", "n": 60, "seed": 1}, "gravity": {"n_neigh": 10}}
    sim = Simulation(build_scene(raw), comm=MPI.COMM_SELF, quiet=True)
    sim.store["pos"][1] = sim.store["pos"][0]
    sim.sort_and_build()
    sim.evaluate(sim.store["vel"], None)
    assert np.all(np.isfinite(sim.store["agrav"])) and np.all(np.isfinite(sim.store["phi"]))


def test_gravity_only_scene_has_no_hydro():
    sim = Simulation(load_scene("plummer", ["run.snapshots=false"]), comm=MPI.COMM_SELF, quiet=True)
    p = sim.pipeline()
    assert p["effects"] == ["smoothing.exact", "gravity.tree"]
    assert [s for s, _, _ in p["stages"]] == ["smoothing", "gravity"]
    for f in ("rho", "P", "cs", "u", "du", "prho2"):
        assert f not in sim.store
    assert "Density" not in p["outputs"] and "Potential" in p["outputs"]


LONG = os.environ.get("PARSPH_LONG_TESTS") == "1"


@pytest.mark.slow
@pytest.mark.parametrize("n, lost", [
    (4000, (0.008, 0.03)),
    pytest.param(10000, (0.005, 0.01), marks=pytest.mark.skipif(
        not LONG, reason="6 minutes: PARSPH_LONG_TESTS=1 runs the catalogue's 10^4")),
])
def test_evrard_collapse(run, tmp_path, n, lost):
    """Omega(0) = -2/3 within 1% (softening and discreteness), thermal energy
    0.05, a collapse and bounce to t = 3 that loses E_tot at the ~1% level the
    thesis names (the force omits the dh/dt terms: measured 1.62% at N = 4000,
    0.94% at 10^4), while the time-integrated Omega closes the total to 1e-3
    (measured 1.6e-4 and 1.1e-4). Omega(0): -0.6619 and -0.6641."""
    sim = run("evrard", ["run.snapshots=false", f"initial.n={n}"])
    d = read_diagnostics(tmp_path)
    assert d["E_pot"][0] == pytest.approx(-2 / 3, rel=0.01)
    assert d["E_therm"][0] == pytest.approx(0.05, rel=1e-12)
    assert sim.t == pytest.approx(3.0)
    drift = relative_drift(d["E_tot"])
    assert lost[0] < drift < lost[1], drift
    drift_int = relative_drift(d["E_tot_int"])
    assert drift_int < 1e-3, drift_int
    assert np.max(d["E_kin"]) > 0.3  # it did collapse and bounce


@pytest.mark.slow
def test_evrard_collapse_gradh(run, tmp_path):
    """Grad-h SPH with the softening terms, N = 2000 to t = 3 through the bounce:
    E_tot itself (no bookkeeping) to 1e-3. Measured 2.7e-4 (the thesis's SPH:
    2.4e-2); at N = 10^4, 9.2e-5 (docs/accuracy.md)."""
    sim = run("evrard", ["initial.n=2000", "run.snapshots=false", "run.output_every=0",
                         "hydro.formulation=gradh"])
    d = read_diagnostics(tmp_path)
    assert sim.t == pytest.approx(3.0)
    drift = relative_drift(d["E_tot"])
    assert drift < 1e-3, drift
    assert np.max(d["E_kin"]) > 0.25  # it did collapse and bounce (0.29 at this N)


@pytest.mark.slow
def test_plummer_equilibrium(run, tmp_path):
    """Gravity only, N = 10^4: the 10, 50, 90% Lagrangian radii stay within 5%
    over 10 crossing times (t = 28.3); total energy to 1e-3."""
    from parsph.io.snapshot import read_snapshot

    run("plummer", ["initial.n=10000"])

    def radii(d):
        return lagrangian_radii(d["Coordinates"], d["Masses"], (0.1, 0.5, 0.9))

    snaps = sorted(tmp_path.glob("snap_*.h5"))
    r0 = radii(read_snapshot(snaps[0]))
    assert read_snapshot(snaps[-1])["Time"] == pytest.approx(28.3)
    for snap in snaps[1:]:
        assert np.all(np.abs(radii(read_snapshot(snap)) / r0 - 1) < 0.05), snap.name
    assert relative_drift(read_diagnostics(tmp_path)["E_tot"]) < 1e-3


@pytest.mark.slow
def test_static_polytrope(run, tmp_path):
    """n = 1.5 polytrope, N = 5000, viscosity on (the catalogue scene: a glass
    stretched and relaxed for 5 dynamical times): the radius of 90% of the mass
    drifts less than 2% over 10 dynamical times (measured 0.81%; 2.7% from the
    unrelaxed lattice this test used before)."""
    from parsph.io.snapshot import read_snapshot

    run("polytrope", [])

    def r90(d):
        return lagrangian_radii(d["Coordinates"], d["Masses"], (0.9,))[0]

    snaps = sorted(tmp_path.glob("snap_*.h5"))
    r0 = r90(read_snapshot(snaps[0]))
    assert len(snaps) == 11
    for snap in snaps[1:]:
        assert abs(r90(read_snapshot(snap)) / r0 - 1) < 0.02, snap.name
