"""The rotating cloud (initial.kind = "rotating_cloud") and the cloud_collapse scene:
the generator gives the requested mass, radius, rotation and m = 2 perturbation with
no net momentum, and in a collapse with the barotropic EOS the gas stays exactly
isothermal up to rho_1 and heats only above it, while L_z is conserved."""
import math

import numpy as np
import pytest
from mpi4py import MPI
from scipy.spatial.distance import pdist

from parsph.prepare import prepare, simulation
from parsph.errors import SceneError
from parsph.ics import GENERATORS
from parsph.ics.cloud import RotatingCloud, omega_of_beta, perturb_azimuth
from parsph.scene import load_scene

#: the catalogue cloud: 1 Msun, R = 5e16 cm = 3342.29 au (code units msun, au, G = 1)
RADIUS = 3342.29
RHO0 = 3.0 / (4.0 * math.pi * RADIUS**3)
T_FF = math.sqrt(3.0 * math.pi / (32.0 * RHO0))


def cloud(sets):
    scene = load_scene("cloud_collapse", sets)
    prepare(scene, MPI.COMM_SELF)
    return scene, RotatingCloud.generate(scene.initial, scene)


def azimuthal_moments(pos):
    """2 <cos 2 phi> and 2 <sin 2 phi> over equal-mass particles: for a density
    rho0 (1 + A cos 2 phi) these are A and 0."""
    phi = np.arctan2(pos[:, 1], pos[:, 0])
    return 2.0 * np.mean(np.cos(2.0 * phi)), 2.0 * np.mean(np.sin(2.0 * phi))


def test_registered():
    assert GENERATORS["rotating_cloud"] is RotatingCloud


def test_azimuth_map_solves_the_mass_equation():
    """phi0 = phi + (A / 2) sin 2 phi (equal mass below phi and below phi0), monotone."""
    phi0 = np.linspace(-math.pi, math.pi, 10001)
    for a in (0.1, 0.5, 0.99):
        phi = perturb_azimuth(phi0, a)
        assert np.max(np.abs(phi + 0.5 * a * np.sin(2 * phi) - phi0)) < 1e-13
        assert np.all(np.diff(phi) > 0)


@pytest.mark.parametrize("amplitude", [0.1, 0.3])
def test_cloud_mass_radius_rotation_perturbation(amplitude):
    """2,000 particles (lattice base). Measured for A = 0.1 (A = 0.3): radius from
    sqrt(5/3 <r^2>) within 7e-8 of R, outermost particle 1.8e-4 inside R;
    2 <cos 2 phi> = 0.0998 (0.2992), 2 <sin 2 phi> = 0.0069 (0.0070);
    E_rot / (3/5 G M^2 / R) = 0.1596 and E_rot over the particles' own point-mass
    |E_grav| = 0.1610 (0.1603) for beta = 0.16; momentum 5e-18 (1.6e-17) of M Omega R."""
    n, beta = 2000, 0.16
    scene, ic = cloud([f"initial.n={n}", f"initial.amplitude={amplitude}",
                       f"initial.beta={beta}"])
    pos, vel, m = ic["pos"], ic["vel"], ic["mass"]
    G, M, R = scene.gravity.G, scene.initial.mass, scene.initial.radius
    assert R == RADIUS and M == 1.0
    assert pos.shape == (n, 3) and vel.shape == (n, 3)
    # equal masses, the requested total
    assert np.all(m == m[0]) and m.sum() == pytest.approx(M, rel=1e-14)
    # radius: a uniform sphere has <r^2> = 3/5 R^2; nothing lies outside R
    r = np.linalg.norm(pos, axis=1)
    assert math.sqrt(5.0 / 3.0 * np.mean(r**2)) == pytest.approx(R, rel=1e-4)
    assert r.max() < R * (1 + 1e-3)
    # solid-body rotation about z with Omega^2 = 3 beta G M / R^3
    omega = omega_of_beta(beta, M, R, G)
    assert np.max(np.abs(vel[:, 0] + omega * pos[:, 1])) < 1e-12 * omega * R
    assert np.max(np.abs(vel[:, 1] - omega * pos[:, 0])) < 1e-12 * omega * R
    assert np.all(vel[:, 2] == 0.0)
    e_rot = 0.5 * np.sum(m * np.sum(vel**2, axis=1))
    assert e_rot / (0.6 * G * M**2 / R) == pytest.approx(beta, rel=0.005)
    e_grav = -G * m[0] ** 2 * np.sum(1.0 / pdist(pos))  # the particles' own, point masses
    assert e_rot / abs(e_grav) == pytest.approx(beta, rel=0.02)
    # m = 2 perturbation measured from the azimuths
    a_cos, a_sin = azimuthal_moments(pos)
    assert a_cos == pytest.approx(amplitude, abs=0.005)
    assert abs(a_sin) < 0.01
    # no net momentum, centre of mass at the origin
    assert np.max(np.abs(np.sum(m[:, None] * vel, axis=0))) < 1e-14 * M * omega * R
    assert np.max(np.abs(np.sum(m[:, None] * pos, axis=0))) < 1e-14 * M * R


def test_unperturbed_base_has_no_m2_and_glass_base(tmp_path, monkeypatch):
    """Without the perturbation the lattice ball has no m = 2 content (measured
    2 <cos 2 phi> = 2.1e-4, 2 <sin 2 phi> = 7.0e-3); a glass base (1,000 particles)
    gives A = 0.1 to 0.015 (measured 0.108; 0.098 at 2,000)."""
    a_cos, a_sin = azimuthal_moments(cloud(["initial.n=2000", "initial.amplitude=0"])[1]["pos"])
    assert abs(a_cos) < 0.002 and abs(a_sin) < 0.01
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))
    _, ic = cloud(["initial.n=1000", "initial.base=glass"])
    a_cos, _ = azimuthal_moments(ic["pos"])
    assert a_cos == pytest.approx(0.1, abs=0.015)
    r = np.linalg.norm(ic["pos"], axis=1)
    assert math.sqrt(5.0 / 3.0 * np.mean(r**2)) == pytest.approx(RADIUS, rel=1e-3)


def test_cloud_needs_gravity_and_u0():
    scene = load_scene("cloud_collapse", ["gravity=off"])
    with pytest.raises(SceneError, match=r"rotating_cloud.*\[gravity\]"):
        RotatingCloud.generate(scene.initial, scene)
    scene = load_scene("cloud_collapse", ["eos.kind=ideal"])
    with pytest.raises(SceneError, match="initial.u0 > 0"):
        RotatingCloud.generate(scene.initial, scene)
    scene = load_scene("cloud_collapse", ["eos.kind=ideal", "initial.u0=1e-5"])
    assert np.all(RotatingCloud.generate(scene.initial, scene)["u"] == 1e-5)


def collapse(tmp_path, rho_1, t_end, extra=()):
    """The catalogue scene at 2,000 particles with the barotropic thresholds moved to
    rho_1 (Bate's ratios kept), so that the run gets above rho_1 in seconds. At this
    resolution 2 N_N m = 0.05 Msun, below the Jeans mass at 20 rho0 (0.063 Msun)."""
    sets = ["initial.n=2000", f"eos.rho_1={rho_1!r}", f"eos.rho_2={5.7e5 * rho_1!r}",
            f"eos.rho_3={1e10 * rho_1!r}", f"run.t_end={t_end!r}", "run.output_every=0",
            "run.snapshots=false", *extra]
    sim = simulation(load_scene("cloud_collapse", sets), comm=MPI.COMM_SELF, out_dir=tmp_path,
                     quiet=True)
    sim.run()
    diag = np.genfromtxt(tmp_path / "diagnostics.csv", delimiter=",", names=True)
    return sim, diag


def test_collapse_heats_only_above_rho_1(tmp_path):
    """rho_1 = 20 rho0, to 1.3 t_ff (78 steps, ~5 s serial). Measured: 354 of 2,000
    particles above rho_1, rho_max = 4.6 rho_1; P / rho = cs^2 to 2.2e-16 below rho_1,
    and (rho / rho_1)^0.4 cs^2 to 4.4e-16 above (all on the 7/5 piece, min P / rho
    1.0005 cs^2); max |dL_z / L_z| 8.4e-6 with the tree (theta 0.5)."""
    rho_1 = 20.0 * RHO0
    sim, diag = collapse(tmp_path, rho_1, 1.3 * T_FF)
    assert sim.t == pytest.approx(1.3 * T_FF)
    s, eos = sim.store, sim.scene.eos
    rho, P = s["rho"], s["P"]
    assert np.all(np.isfinite(rho)) and np.all(np.isfinite(P))
    below, above = rho <= rho_1, rho > rho_1
    assert above.sum() > 100, above.sum()  # it really collapsed past rho_1
    assert rho.max() > 3 * rho_1
    # isothermal (cs = 10 K) at and below rho_1, to rounding
    assert np.max(np.abs(P[below] / rho[below] / eos.cs**2 - 1)) < 1e-12
    # hotter above, and exactly on the gamma = 7/5 piece P = cs^2 rho_1 (rho / rho_1)^(7/5)
    assert np.all(P[above] / rho[above] > eos.cs**2)
    assert rho.max() < eos.rho_2
    expected = eos.cs**2 * (rho[above] / rho_1) ** 0.4
    assert np.max(np.abs(P[above] / rho[above] / expected - 1)) < 1e-12
    # angular momentum: the tree's pair forces are not exactly antisymmetric
    assert diag["Lz"][0] > 0
    assert np.max(np.abs(diag["Lz"] / diag["Lz"][0] - 1)) < 1e-4


def test_collapse_direct_gravity_conserves_lz(tmp_path):
    """Direct summation (antisymmetric pair forces) to 1.2 t_ff: L_z to rounding
    (measured 2.6e-15) and linear momentum 7e-16 of M Omega R."""
    sim, diag = collapse(tmp_path, 20.0 * RHO0, 1.2 * T_FF, ["gravity.method=direct"])
    assert np.max(np.abs(diag["Lz"] / diag["Lz"][0] - 1)) < 1e-12
    omega_r = omega_of_beta(0.16, 1.0, RADIUS, 1.0) * RADIUS
    p = np.stack([diag["px"], diag["py"], diag["pz"]])
    assert np.max(np.abs(p)) < 1e-12 * omega_r
