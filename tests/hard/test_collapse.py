"""Cold collapses: the time step shrinks smoothly, nothing goes non-finite,
and energy holds to the stated bounds.

With the thesis's SPH, E_tot (kinetic + thermal + the softened Omega) is not
conserved exactly when h varies: the force has no dh/dt terms (docs/physics.md).
The thesis's check is E_tot_int, with Omega integrated in time by
dOmega/dt = -sum m v . a_grav; that is the tight bound there. Grad-h SPH and
grad-h softening conserve E_tot itself: the tight bound is on E_tot."""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.hard


def diagnostics(path):
    return np.genfromtxt(path / "diagnostics.csv", delimiter=",", names=True)


def largest_shrink(d) -> float:
    """Largest dt_n / dt_(n+1) between consecutive steps (the last, cut to
    reach t_end, excluded)."""
    dt = d["dt"][1:-1]
    return float(np.max(dt[:-1] / dt[1:]))


def drift(d, column) -> float:
    return float(np.max(np.abs(d[column] / d[column][0] - 1)))


@pytest.mark.parametrize("formulation", ["thesis", "gradh"])
def test_cold_evrard_collapse(run, tmp_path, formulation):
    """Evrard sphere with u0 = 0.001 (50x colder than the standard test), N = 2000,
    through the bounce (t = 1.5). Measured: largest one-step shrink of dt 1.69,
    |dE_tot_int/E| 1.5e-4, |dE_tot/E| 3.2% (the thesis); |dE_tot/E| 3.7e-4 (grad-h)."""
    sim = run("evrard", ["initial.n=2000", "initial.u0=0.001", "run.t_end=1.5",
                         "run.output_every=0", "run.snapshots=false",
                         f"hydro.formulation={formulation}"])
    d = diagnostics(tmp_path)
    assert sim.t == pytest.approx(1.5)
    for f in ("pos", "vel", "u", "h", "rho"):
        assert np.all(np.isfinite(sim.store[f])), f
    assert sim.store["u"].min() > 0
    assert largest_shrink(d) < 2.0
    if formulation == "gradh":
        assert drift(d, "E_tot") < 5e-3
    else:
        assert drift(d, "E_tot_int") < 1e-3
        assert drift(d, "E_tot") < 0.05
    # it really collapsed: the density rose by orders of magnitude
    assert d["rho_max"].max() > 100 * d["rho_max"][0]


def initial_positions(name, sets, tmp_path):
    from mpi4py import MPI

    from parsph.prepare import simulation
    from parsph.scene import load_scene

    return simulation(load_scene(name, sets), comm=MPI.COMM_SELF, out_dir=tmp_path / "ics",
                      quiet=True).store["pos"]


def free_fall_radius(t: float) -> float:
    """r / r0 of a pressure-free uniform sphere (G = M = R = 1):
    r = cos^2(b), t = (b + sin b cos b) / sqrt(2)."""
    lo, hi = 0.0, math.pi / 2
    for _ in range(100):
        b = 0.5 * (lo + hi)
        if (b + math.sin(b) * math.cos(b)) / math.sqrt(2.0) < t:
            lo = b
        else:
            hi = b
    return math.cos(b) ** 2


@pytest.mark.parametrize("h_grav", ["hydro", "gradh"])
def test_pressure_free_sphere(run, tmp_path, h_grav):
    """Uniform dust sphere (gravity only, kernel softening), 2000 particles at
    rest, to 85% of the free-fall time t_ff = pi / (2 sqrt 2): the half-mass
    radius follows the analytic collapse (r/r0 = 0.448) to 7%, dt shrinks
    smoothly (largest one-step shrink below 1.5) and E_tot_int holds to 1e-3
    (E_tot drifts 14% as h shrinks). The 7% is the reach of the start's Poisson
    noise, which grows in a cold collapse: seeds 1, 2, 3 of the random sphere
    give +5.9%, +2.8%, +0.5% (always behind the analytic curve: noise and
    softening both slow the collapse); a 10% error in G would move r50 by ~20%.
    With grad-h softening (gravity.h_grav = 'gradh') E_tot itself holds to 5e-3
    (measured 1.0e-4)."""
    t_ff = math.pi / (2 * math.sqrt(2))
    t_end = 0.85 * t_ff
    sets = ["initial.kind=random_sphere", "initial.n=2000", "initial.v_rms=0.0",
            "initial.rotation=0.0", f"run.t_end={t_end}", "run.output_every=0",
            "run.snapshots=false", "integrator.force_factor=0.05", f"gravity.h_grav={h_grav}"]
    sim = run("plummer", sets)
    r0 = np.median(np.linalg.norm(initial_positions("plummer", sets, tmp_path), axis=1))
    d = diagnostics(tmp_path)
    r50 = np.median(np.linalg.norm(sim.store["pos"], axis=1))
    expect = r0 * free_fall_radius(t_end)
    assert abs(r50 / expect - 1) < 0.07, (r50, expect)
    assert np.all(np.isfinite(sim.store["pos"])) and np.all(np.isfinite(sim.store["vel"]))
    assert largest_shrink(d) < 1.5
    if h_grav == "gradh":
        assert drift(d, "E_tot") < 5e-3
    else:
        assert drift(d, "E_tot_int") < 1e-3
