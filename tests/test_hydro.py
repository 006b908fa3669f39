"""SPH hydrodynamics against exact solutions, and conservation.

The error measures (Sod L1, the Sedov kinetic-energy shock radius, energy
drift) live in parsph.analysis.errors, shared with ``parsph study``.
"""
import numpy as np
import pytest

from conftest import by_id
from parsph.analysis.errors import read_diagnostics, relative_drift, sedov_radius_error, sod_l1


def l1_errors(sim):
    return sod_l1(sim.store["pos"][:, 0], sim.store["rho"], sim.store["vel"][:, 0], sim.t)


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["thesis", "gradh"])
def test_sod_1d(run, formulation):
    """512|64 equal-mass particles, N_N = 4: L1 of density and velocity below 0.01
    (the mean over the particles with |x| < 0.5). Measured 0.0030 and 0.0071 (the
    thesis), 0.0034 and 0.0069 (grad-h)."""
    sim = run("sod", ["run.output_every=0", "run.snapshots=false",
                      f"hydro.formulation={formulation}"])
    assert sim.t == pytest.approx(0.2, abs=1e-14)
    l1_rho, l1_v = l1_errors(sim)
    assert l1_rho < 0.01 and l1_v < 0.01, (l1_rho, l1_v)


@pytest.mark.slow
def test_sod_1d_heun(run):
    """The embedded Heun integrator gives the same accuracy (bound 0.01)."""
    sim = run("sod", ["run.output_every=0", "run.snapshots=false", "integrator.kind=heun"])
    l1_rho, l1_v = l1_errors(sim)
    assert l1_rho < 0.01 and l1_v < 0.01, (l1_rho, l1_v)


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["thesis", "gradh"])
def test_sod_3d(run, formulation):
    """3D tube, periodic y and z, lattices of 48|24 per unit length, N_N = 80.
    Bound L1(rho) < 0.02 and L1(v) < 0.04 (measured 0.0149 and 0.0298; grad-h
    0.0159 and 0.0307): the cubic lattice, not the 1D resolution, limits the 3D
    tube (docs/validation.md)."""
    sim = run("sod3d", ["run.output_every=0", "run.snapshots=false",
                        f"hydro.formulation={formulation}"])
    l1_rho, l1_v = l1_errors(sim)
    assert l1_rho < 0.02 and l1_v < 0.04, (l1_rho, l1_v)


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["thesis", "gradh"])
def test_sedov_shock_radius_and_energy(run, tmp_path, formulation):
    """24^3 lattice, E = 1, gamma = 5/3: shock radius within 3% of the
    Sedov-Taylor value at t = 0.03 and 0.05; total energy to 1e-3. Measured
    -0.5%, -0.7%, 1.1e-4 (the thesis); -1.1%, +1.0%, 6.3e-4 (grad-h)."""
    from parsph.io.snapshot import read_snapshot

    run("sedov", ["initial.n=24", f"hydro.formulation={formulation}"])
    checked = 0
    for snap in sorted(tmp_path.glob("snap_*.h5")):
        d = read_snapshot(snap)
        if not any(abs(d["Time"] - t) < 1e-12 for t in (0.03, 0.05)):
            continue
        err = sedov_radius_error(d["Coordinates"], d["Velocities"], d["Masses"], d["Time"],
                                 1.0, 1.0, 5 / 3)
        assert abs(err) < 0.03, (d["Time"], err)
        checked += 1
    assert checked == 2
    drift = relative_drift(read_diagnostics(tmp_path)["E_tot"])
    assert drift < 1e-3, drift


@pytest.mark.parametrize("sets", [
    [],
    ["integrator.kind=heun"],
    ["viscosity.balsara=true"],
    ["viscosity.reconstruct=true"],
    ["hydro.kernel=gaussian", "hydro.h_method=iterative"],
])
def test_momentum_conserved_to_round_off(run, tmp_path, sets):
    """An isolated, rotating, randomly moving gas ball: linear momentum to 1e-12
    of sum m|v| with every option; angular momentum to 1e-12 of sum m|r x v| with
    the leapfrog (pair forces are central; Heun is not symplectic, so its angular
    momentum error is truncation, bounded here at 1e-6)."""
    sim = run("sphere", sets + ["run.max_steps=25", "run.snapshots=false"])
    diag = read_diagnostics(tmp_path)
    m, x, v = sim.store["mass"], sim.store["pos"], sim.store["vel"]
    p_scale = np.sum(m * np.linalg.norm(v, axis=1))
    l_scale = np.sum(m * np.linalg.norm(np.cross(x, v), axis=1))
    for c in ("px", "py", "pz"):
        assert np.max(np.abs(diag[c] - diag[c][0])) < 1e-12 * p_scale, c
    l_bound = 1e-6 if "integrator.kind=heun" in sets else 1e-12
    for c in ("Lx", "Ly", "Lz"):
        assert np.max(np.abs(diag[c] - diag[c][0])) < l_bound * l_scale, c
    assert sim.step_count == 25


@pytest.mark.slow
def test_colliding_streams(run):
    """Mach 10 head-on streams (thesis fig. 2.6): with Monaghan-Gingold viscosity
    no particle crosses the mid-plane; without it the streams pass through each
    other as if free (the wrong-side fraction approaches v t / L = 0.3)."""
    def wrong_side(sim):
        x = by_id(sim, "pos")[:, 0]
        left = np.arange(x.size) < x.size // 2
        overlap = np.quantile(x[left], 0.99) - np.quantile(x[~left], 0.01)
        return np.mean((left & (x > 0)) | (~left & (x < 0))), overlap

    frac, overlap = wrong_side(run("colliding_streams", ["run.snapshots=false"]))
    assert frac < 0.005 and overlap < 0.01, (frac, overlap)
    frac, overlap = wrong_side(run("colliding_streams", ["run.snapshots=false", "viscosity=off"]))
    assert frac > 0.2 and overlap > 0.2, (frac, overlap)


def test_sedov_2d_cylindrical_blast(run, tmp_path):
    """2D (cylindrical) Sedov blast on a 64^2 lattice, N_N = 20: shock radius
    within 3% of xi0 (E t^2 / rho)^(1/4), xi0(5/3, planar-cylindrical) from the
    same similarity solver; energy to 1e-3 (measured +0.3%, +0.5%, 2.3e-4)."""
    from parsph.io.snapshot import read_snapshot

    run("sedov", ["domain.dim=2", "domain.periodic=[true,true,false]", "initial.n=64",
                  "hydro.n_neigh=20", "run.t_end=0.1", "run.output_every=0.05"])
    snaps = sorted(tmp_path.glob("snap_*.h5"))[1:]
    assert len(snaps) == 2
    for snap in snaps:
        d = read_snapshot(snap)
        assert np.all(d["Coordinates"][:, 2] == 0.0)
        err = sedov_radius_error(d["Coordinates"], d["Velocities"], d["Masses"], d["Time"],
                                 1.0, 1.0, 5 / 3, nu=2)
        assert abs(err) < 0.03, (d["Time"], err)
    assert relative_drift(read_diagnostics(tmp_path)["E_tot"]) < 1e-3
