"""The thesis's oscillation test: a standing sound wave in a periodic 1D box,
without artificial viscosity, followed for 5 periods. With the exact
k-th-neighbour h the wave keeps its amplitude; the iterative h update lags the
density by a step and feeds back into the pressure, so the amplitude drifts.

Measured (400 particles, N_N = 4, no viscosity), amplitude / A after 1..5
periods: exact h 0.9994, 0.9896, 0.9611, 0.9157, 0.8607 (800 particles:
0.9990, 0.9912, 0.9730, 0.9433, 0.9054: the slow loss halves with h, a
resolution effect); iterative h 1.607, 3.898, 4.847, 1.751, 0.892 (the
oscillation is driven, not damped, and never settles). The test follows 2
periods: exact within 2%, iterative off by more than 50%.

Wave: isothermal gas (c = 1), 400 particles on [0, 1), v = A sin(2 pi x) with
A = 0.01 c; period 1. The amplitude is phase-independent: for
v = A sin(kx) cos(wt), delta rho / rho = -(A / c) cos(kx) sin(wt), so
sqrt(a_v^2 + (c a_rho)^2) with a_v, a_rho the projections of v on sin(kx) and
of delta rho / rho on cos(kx) is A whatever SPH's (slightly different) sound
speed makes of the phase."""
import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.scene import load_scene

pytestmark = pytest.mark.hard

N, A, PERIODS = 400, 0.01, 2


def wave_file(path):
    x = (np.arange(N) + 0.5) / N
    pos = np.zeros((N, 3))
    pos[:, 0] = x
    vel = np.zeros((N, 3))
    vel[:, 0] = A * np.sin(2 * np.pi * x)
    with h5py.File(path, "w") as f:
        g = f.create_group("PartType0")
        g["Coordinates"], g["Velocities"], g["Masses"] = pos, vel, np.full(N, 1.0 / N)
        g["ParticleIDs"] = np.arange(N)


def amplitudes(h_method, tmp_path, formulation="thesis"):
    """The wave's amplitude at t = 1, 2, ..., PERIODS, relative to A."""
    wave_file(tmp_path / "wave.h5")
    sets = ["initial=off", "initial.kind=file", f"initial.file={tmp_path / 'wave.h5'}",
            "eos.kind=isothermal", "eos.cs=1.0", "viscosity=off", f"hydro.h_method={h_method}",
            f"hydro.formulation={formulation}",
            "hydro.n_neigh=4", "domain.box_lo=[0.0, 0.0, 0.0]", "domain.box_hi=[1.0, 0.0, 0.0]",
            f"run.t_end={PERIODS}", "run.output_every=1.0",
            "run.snapshots=false"]
    sim = Simulation(load_scene("sod", sets), comm=MPI.COMM_SELF,
                     out_dir=tmp_path / f"{h_method}_{formulation}", quiet=True)
    out = []
    sim.initialise()
    for k in range(1, PERIODS + 1):
        while sim.t < k - 1e-9:
            sim.step()
        x, v, rho = sim.store["pos"][:, 0], sim.store["vel"][:, 0], sim.store["rho"]
        a_v = 2.0 * np.mean(v * np.sin(2 * np.pi * x))
        a_rho = 2.0 * np.mean((rho / rho.mean() - 1.0) * np.cos(2 * np.pi * x))
        out.append(np.hypot(a_v, a_rho) / A)
    return np.array(out)


def test_exact_h_keeps_the_amplitude_iterative_h_drifts(tmp_path):
    exact = amplitudes("exact", tmp_path)
    iterative = amplitudes("iterative", tmp_path)
    print(f"amplitude / A after 1..{PERIODS} periods: exact {np.round(exact, 4)}, "
          f"iterative {np.round(iterative, 4)}")
    assert np.all(np.abs(exact - 1) < 0.02), exact
    assert np.max(np.abs(iterative - 1)) > 0.5, iterative


def test_gradh_keeps_the_amplitude(tmp_path):
    """Grad-h SPH (h tied to the density, solved each step): within the 2% of
    the exact h. Measured 0.9999, 0.9995 after 1 and 2 periods (exact h: 0.9994, 0.9896)."""
    gradh = amplitudes("exact", tmp_path, "gradh")
    print(f"amplitude / A after 1..{PERIODS} periods, grad-h: {np.round(gradh, 4)}")
    assert np.all(np.abs(gradh - 1) < 0.02), gradh
