"""The sound speed of the hydrogen-helium EOS against a sound wave of the SPH
code itself, in dissociating and in ionising gas; and a run that leaves the
tables stops naming the particle.

SPH evolves u by du/dt = (P / rho^2) drho/dt, so a small wave travels at
c^2 = (dP/drho) along that path = Gamma_1 P / rho: on the dissociation
plateau Gamma_1 = 1 + k T_diss / E_diss = 1.0385 (the model's composition
follows u there, not T), in partly ionised gas the Saha value. The wave is a
standing one, v = A sin(2 pi x) on the periodic [0, 1) at rest density and u;
a_v(t) = 2 <v sin(2 pi x)> = A cos(omega t), whose zero crossings at a quarter
and three quarters of the period give omega without any fit."""
import math

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.physics import h2_he
from parsph.physics.ionisation import ionised_state
from parsph.scene import load_scene
from parsph.units import AU, EV, K_B, MSUN, Units

X, Y, T_DISS = 0.7, 0.28, 2000.0
N = 200
UNITS = Units.from_cgs(MSUN, AU)
RHO_UNIT = MSUN / AU**3          # 5.94e-7 g/cm^3


def ic_file(path, rho_cgs, u_cgs, vel, ids=None):
    x = (np.arange(N) + 0.5) / N
    pos = np.zeros((N, 3))
    pos[:, 0] = x
    v = np.zeros((N, 3))
    v[:, 0] = vel(x)
    with h5py.File(path, "w") as f:
        g = f.create_group("PartType0")
        g["Coordinates"], g["Velocities"] = pos, v
        g["Masses"] = np.full(N, rho_cgs / RHO_UNIT / N)
        g["InternalEnergy"] = np.broadcast_to(u_cgs / UNITS.energy_per_mass_cgs, (N,)).copy()
        g["ParticleIDs"] = np.arange(N) if ids is None else ids


def scene_sets(path, t_end):
    return ["initial=off", "initial.kind=file", f"initial.file={path}", "eos.kind=h2_he",
            "units.mass=msun", "units.length=au", "viscosity=off", "hydro.h_method=exact",
            "hydro.n_neigh=4", "domain.box_lo=[0.0, 0.0, 0.0]",
            "domain.box_hi=[1.0, 0.0, 0.0]", f"run.t_end={t_end}", "run.snapshots=false"]


def measured_speed(tmp_path, rho_cgs, u_cgs, c_expect):
    """The phase speed of the SPH wave (code units), from a_v's zero crossings."""
    amp = 1e-3 * c_expect
    ic_file(tmp_path / "wave.h5", rho_cgs, u_cgs, lambda x: amp * np.sin(2 * np.pi * x))
    period = 1.0 / c_expect
    sim = Simulation(load_scene("sod", scene_sets(tmp_path / "wave.h5", 0.85 * period)),
                     comm=MPI.COMM_SELF, out_dir=tmp_path / "run", quiet=True)
    sim.initialise()
    t, a = [sim.t], [amp]
    while sim.t < 0.85 * period:
        sim.step()
        x, v = sim.store["pos"][:, 0], sim.store["vel"][:, 0]
        t.append(sim.t)
        a.append(2.0 * np.mean(v * np.sin(2 * np.pi * x)))
    t, a = np.array(t), np.array(a)
    k = np.flatnonzero(np.sign(a[1:]) != np.sign(a[:-1]))
    assert k.size == 2, k
    zeros = t[k] - a[k] * (t[k + 1] - t[k]) / (a[k + 1] - a[k])
    return 1.0 / (2.0 * (zeros[1] - zeros[0])), sim


def test_sound_wave_on_the_dissociation_plateau(tmp_path):
    """A quarter of the molecules dissociated: Gamma_1 = 1.0385, c = 2.949 km/s; the
    old Gamma_eff = 1 + P / (rho u) = 1.155 would give 5% more."""
    table = h2_he.h2_he_table(X, Y, T_DISS)
    u = h2_he.u_of_T(T_DISS, X, Y, T_DISS) + 0.25 * h2_he.latent_heat(X)
    rho = 1e-9
    _, _, prho, g = h2_he.h2_he_state(rho, np.array([u]), table)
    assert g[0] == pytest.approx(1.0 + K_B * T_DISS / (4.48 * EV), rel=1e-14)
    c = math.sqrt(g[0] * prho[0])                                       # cm/s
    c_old = math.sqrt((1.0 + prho[0] / u) * prho[0])
    assert c_old / c > 1.05 and 1.0 + prho[0] / u == pytest.approx(1.155, abs=1e-3)
    got, sim = measured_speed(tmp_path, rho, u, c / UNITS.velocity_cm_s)
    got *= UNITS.velocity_cm_s
    print(f"plateau: SPH wave {got / 1e5:.4f} km/s, sqrt(Gamma_1 P/rho) {c / 1e5:.4f}, "
          f"old {c_old / 1e5:.4f}")
    assert got == pytest.approx(c, rel=2e-3)
    # the wave stayed on the plateau: every particle at T_diss
    T, _ = h2_he.temperature_h2_he(sim.store["rho"], sim.store["u"], table,
                                   u_to_cgs=UNITS.energy_per_mass_cgs, rho_to_cgs=RHO_UNIT)
    assert np.all(T == T_DISS)


def test_sound_wave_in_partly_ionised_gas(tmp_path):
    """1e-10 g/cm^3 at 1e4 K: hydrogen 90% ionised, Gamma_1 = 1.171 (Saha, the
    tables), c = 11.6 km/s; frozen composition (5/3) would give 19% more, the old
    Gamma_eff = 1 + P / (rho u) (u now holds the ionisation energy) 3% less."""
    table = h2_he.h2_he_table(X, Y, T_DISS)
    rho = 1e-10
    u = h2_he.u_of_T(1e4, X, Y, T_DISS, rho=rho)
    _, _, prho, g = h2_he.h2_he_state(rho, np.array([u]), table)
    assert g[0] == pytest.approx(float(ionised_state(rho, 1e4, X, Y)["gamma1"]), abs=1e-4)
    c = math.sqrt(g[0] * prho[0])
    c_old = math.sqrt((1.0 + prho[0] / u) * prho[0])
    assert c_old / c < 0.975 and math.sqrt(5.0 / 3.0 * prho[0]) / c > 1.18
    got, _ = measured_speed(tmp_path, rho, u, c / UNITS.velocity_cm_s)
    got *= UNITS.velocity_cm_s
    print(f"ionising: SPH wave {got / 1e5:.4f} km/s, sqrt(Gamma_1 P/rho) {c / 1e5:.4f}, "
          f"old {c_old / 1e5:.4f}")
    assert got == pytest.approx(c, rel=2e-3)


def test_a_run_off_the_tables_stops_naming_the_particle(tmp_path):
    """One particle at 2e8 K among gas at 1e4 K: the first EOS evaluation stops the
    run with its ID and T."""
    rho = 1e-6
    u = np.full(N, h2_he.u_of_T(1e4, X, Y, T_DISS, rho=rho))
    u[17] = h2_he.u_of_T(2e8, X, Y, T_DISS, rho=rho)
    ic_file(tmp_path / "hot.h5", rho, u, lambda x: 0.0 * x, ids=np.arange(N) + 1000)
    sim = Simulation(load_scene("sod", scene_sets(tmp_path / "hot.h5", 1.0)),
                     comm=MPI.COMM_SELF, out_dir=tmp_path / "run", quiet=True)
    with pytest.raises(h2_he.OutOfTableError, match=r"particle ID 1017 .*T = 2e\+08 K"):
        sim.run()
