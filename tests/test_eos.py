"""Equations of state and units: barotropic pieces, the H2/He tables, code units."""
import math

import h5py
import numpy as np
import pytest

from parsph.errors import SceneError
from parsph.physics import h2_he
from parsph.physics.eos import BAROTROPIC_GAMMAS, pressure_barotropic
from parsph.scene import apply_overrides, build_scene, catalogue, read_toml
from parsph.units import AU, EV, K_B, M_H, MSUN, YEAR, Units

X, Y, T_DISS = 0.7, 0.28, 2000.0
THRESHOLDS = (1.0, 5.7e5, 1e10)


@pytest.fixture(scope="module")
def table():
    return h2_he.h2_he_table(X, Y, T_DISS)


# ---- units ----------------------------------------------------------------
def test_msun_au_time_unit_from_gm_sun():
    u = Units.from_cgs(MSUN, AU)
    # G M_sun is the IAU nominal 1.3271244e26 cm^3/s^2 exactly, so t = sqrt(au^3 / GM)
    expect = math.sqrt(AU**3 / 1.3271244e26) / YEAR
    assert abs(u.time_s / YEAR / expect - 1.0) < 1e-10
    # and a circular orbit at 1 au takes 2 pi time units: one sidereal year, 365.25636 d
    assert abs(2 * math.pi * u.time_s / 86400.0 / 365.25636 - 1.0) < 2e-5
    assert abs(u.G - 1.0) < 1e-14


def test_gas_constant_in_code_units():
    u = Units.from_cgs(MSUN, AU)
    assert u.gas_constant == pytest.approx(K_B / M_H / u.velocity_cm_s**2, rel=1e-15)
    with pytest.raises(SceneError):
        Units().gas_constant


def _sod(sets):
    return build_scene(apply_overrides(read_toml(catalogue()["sod"]), sets))


def test_units_table_names_and_numbers():
    s = _sod(["units.mass=msun", "units.length=rsun"])
    assert Units.from_scene(s.units).length_cm == 6.957e10
    s = _sod(["units.mass=1.989e33", "units.length=3.0e18"])
    assert Units.from_scene(s.units).mass_g == 1.989e33
    assert not Units.from_scene(_sod([]).units).physical


@pytest.mark.parametrize("sets,expect", [
    (["units.mass=msol", "units.length=au"], "units.mass = 'msol': unknown unit; allowed"),
    (["units.mass=msun", "units.length=lightyear"], "'au'"),
    (["units.mass=msun"], "must be given together"),
    (["units.mass=-1.0", "units.length=au"], "positive"),
    (["units.mass=true", "units.length=au"], "units.mass"),
    (["eos.kind=h2_he"], "needs physical units"),
    (["eos.kind=barotropic", "eos.rho_2=0.5"], "rho_1 < rho_2 < rho_3"),
])
def test_unit_and_eos_errors(sets, expect):
    with pytest.raises(SceneError) as exc:
        _sod(sets)
    assert expect in str(exc.value), str(exc.value)


def test_physical_units_fix_g_to_one():
    raw = apply_overrides(read_toml(catalogue()["plummer"]),
                          ["units.mass=msun", "units.length=au", "gravity.G=2.0"])
    with pytest.raises(SceneError, match="G = 1 in code units"):
        build_scene(raw)


def test_snapshot_units_of_a_physical_scene(run, tmp_path):
    sim = run("sod", ["units.mass=msun", "units.length=au", "run.max_steps=1"])
    u = Units.from_cgs(MSUN, AU)
    assert sim.units == u
    snaps = sorted(tmp_path.glob("**/snap_*.h5"))
    assert snaps
    with h5py.File(snaps[-1]) as f:
        a = f["Units"].attrs
        assert a["UnitMass_in_g"] == MSUN and a["UnitLength_in_cm"] == AU
        assert abs(a["UnitTime_in_s"] / YEAR - u.time_s / YEAR) < 1e-10 * u.time_s / YEAR
        assert a["UnitVelocity_in_cm_per_s"] == pytest.approx(AU / u.time_s, rel=1e-15)
        assert f["PartType0/Coordinates"].attrs["CGSConversionFactor"] == pytest.approx(AU)


# ---- barotropic -----------------------------------------------------------
def test_barotropic_pressure_continuous_at_every_threshold():
    for r in THRESHOLDS:
        below, _ = pressure_barotropic(np.array([r * (1 - 1e-15), r]), 0.3, THRESHOLDS)
        above, _ = pressure_barotropic(np.array([np.nextafter(r, np.inf)]), 0.3, THRESHOLDS)
        assert abs(above[0] / below[1] - 1.0) < 1e-12
        assert abs(below[0] / below[1] - 1.0) < 1e-12


def test_barotropic_isothermal_below_rho_1_and_heats_above():
    cs = 0.3
    rho = np.logspace(-6, 0, 50)
    p, c = pressure_barotropic(rho, cs, THRESHOLDS)
    np.testing.assert_allclose(p / rho, cs * cs, rtol=2e-16)
    np.testing.assert_allclose(c, cs, rtol=2e-16)
    rho = np.logspace(0.01, 14, 200)
    p, c = pressure_barotropic(rho, cs, THRESHOLDS)
    assert np.all(np.diff(p / rho) > 0) and np.all(p / rho > cs * cs)
    # local exponent d ln P / d ln rho of each piece
    for lo, hi, g in zip(THRESHOLDS[:2] + (THRESHOLDS[2],), THRESHOLDS[1:] + (1e14,),
                         BAROTROPIC_GAMMAS[1:]):
        r = np.array([lo * 1.5, hi / 1.5])
        pp, cc = pressure_barotropic(r, cs, THRESHOLDS)
        assert math.log(pp[1] / pp[0]) / math.log(r[1] / r[0]) == pytest.approx(g, rel=1e-12)
        np.testing.assert_allclose(cc**2, g * pp / r, rtol=1e-14)


def test_barotropic_scene_runs_without_u(run):
    sim = run("sod", ["eos.kind=barotropic", "eos.cs=1.0", "eos.rho_1=0.5", "eos.rho_2=10.0",
                      "eos.rho_3=100.0", "run.max_steps=3"])
    assert not sim.scene.energy_equation
    assert "u" not in sim.store and "du" not in sim.store
    assert sim.step_count == 3
    rho, P = sim.store["rho"], sim.store["P"]
    low = rho <= 0.5
    assert low.any() and (~low).any()
    np.testing.assert_allclose(P[low] / rho[low], 1.0, rtol=1e-15)
    assert np.all(P[~low] / rho[~low] > 1.0)


def test_h2_he_scene_runs_with_u(run):
    sim = run("sod", ["units.mass=msun", "units.length=pc", "eos.kind=h2_he",
                      "run.max_steps=3"])
    s, units = sim.store, sim.units
    assert "u" in s and sim.scene.energy_equation
    tab = h2_he.h2_he_table(X, Y, T_DISS)
    T = tab.temperature(s["u"] * units.energy_per_mass_cgs)
    # sod has u = 1.5 and 2 (v_unit = 66 m/s for msun/pc): a gas of about 2 K
    assert 1.5 < T.min() and T.max() < 2.5
    # P was evaluated at the force time, from u predicted there: equal to the
    # half-kick difference
    np.testing.assert_allclose(s["P"], s["rho"] * units.gas_constant * T / tab.mu_of_u(
        s["u"] * units.energy_per_mass_cgs), rtol=5e-3)


# ---- hydrogen-helium ------------------------------------------------------
def _closed_u(T):
    """u(T) per gram of the molecular gas in closed form: translation, the
    rotational mean energy of the partition functions, the oscillator's."""
    T = np.asarray(T, dtype=float)
    return K_B / M_H * (0.5 * X * (1.5 * T + h2_he.u_rot(T) + h2_he.THETA_VIB
                                   / np.expm1(h2_he.THETA_VIB / T)) + 0.25 * Y * 1.5 * T)


def test_gamma1_is_cp_over_cv_where_the_composition_is_frozen(table):
    """Gamma_1 of the tables against c_p / c_v = 1 + (k / (mu m_H)) / c_v, c_v the
    derivative of the closed-form energy (not the variance formula the tables use)."""
    T = np.array([50.0, 300.0])
    d = 1e-4 * T
    cv = (_closed_u(T + d) - _closed_u(T - d)) / (2 * d)
    cp_cv = 1.0 + K_B / (h2_he.mu_molecular(X, Y) * M_H) / cv
    u = np.array([h2_he.u_of_T(t, X, Y, T_DISS) for t in T])
    _, _, _, g = h2_he.h2_he_state(1e-10, u, table)
    np.testing.assert_allclose(g, cp_cv, rtol=2e-7)
    assert g[0] == pytest.approx(1.66494, abs=1e-5) and g[1] == pytest.approx(1.43500, abs=1e-5)
    # 1e4 K is atomic and the ionisation is frozen only when dense: at 1e2 g/cm^3 Saha
    # leaves x = 2.8e-6 and c_p / c_v = 5/3 holds to 1.4e-4; at 1e-10 g/cm^3 the gas
    # is 90% ionised and Gamma_1 = 1.17
    for rho, expect, tol in ((1e2, 5.0 / 3.0, 2e-4), (1e-10, 1.1714, 1e-3)):
        u = h2_he.u_of_T(1e4, X, Y, T_DISS, rho=rho)
        T, _, _, g = h2_he.h2_he_state(rho, np.array([u]), table)
        assert T[0] == pytest.approx(1e4, rel=2e-4)
        assert g[0] == pytest.approx(expect, abs=tol), (rho, g)


def test_gamma1_on_the_dissociation_plateau(table):
    """On the plateau P / rho = (k/m_H) T_diss / mu(u) with 1/mu linear in u, so
    Gamma_1 = 1 + (k/m_H) T_diss d(1/mu)/du = 1 + k T_diss / E_diss; the old
    Gamma_eff = 1 + P / (rho u) was 1.23 at a tenth of it."""
    u0 = h2_he.u_of_T(T_DISS, X, Y, T_DISS)
    u = u0 + np.array([0.1, 0.5, 0.9]) * h2_he.latent_heat(X)
    _, mu, prho, g = h2_he.h2_he_state(1e-8, u, table)
    np.testing.assert_allclose(g, 1.0 + K_B * T_DISS / (4.48 * EV), rtol=1e-14)
    assert g[0] == pytest.approx(1.03847, abs=1e-5)
    assert 1.0 + prho[0] / u[0] == pytest.approx(1.23, abs=0.01)
    P, c = h2_he.pressure_h2_he(np.full(3, 1e-8), u, table)
    np.testing.assert_allclose(c, np.sqrt(g * prho), rtol=1e-14)


def test_rotational_rise_of_cv():
    cv = h2_he.cv_h2(np.array([20.0, 50.0, 300.0]))
    assert abs(cv[0] - 1.5) < 1e-6
    assert 1.5 <= cv[1] < 1.52       # rotation barely excited at 50 K
    assert 2.4 < cv[2] < 2.55        # close to 5/2 at 300 K (normal hydrogen: ~2.47)
    # high-T limit of rotation is 1 (two classical degrees of freedom)
    assert h2_he.cv_rot(np.array([2000.0]))[0] == pytest.approx(1.0, abs=0.01)


def test_integrated_u_matches_partition_function_energy():
    T = np.array([30.0, 100.0, 300.0, 1500.0])
    closed = _closed_u(T)
    quad = np.array([h2_he.u_of_T(t, X, Y, T_DISS) for t in T])
    np.testing.assert_allclose(quad, closed, rtol=1e-10)


def test_dissociation_plateau_absorbs_448_ev_per_molecule(table):
    eps = 1e-6
    jump = h2_he.u_of_T(T_DISS * (1 + eps), X, Y, T_DISS) - h2_he.u_of_T(T_DISS, X, Y, T_DISS)
    per_molecule = jump / (0.5 * X / M_H) / EV
    assert per_molecule == pytest.approx(4.48, rel=1e-5)
    plateau = table.T == T_DISS
    assert (table.u[plateau][-1] - table.u[plateau][0]) / (0.5 * X / M_H) / EV == \
        pytest.approx(4.48, rel=1e-12)


def test_mu_molecular_to_atomic(table):
    assert h2_he.mu_molecular(X, Y) == pytest.approx(1 / 0.42, rel=1e-15)   # 2.381
    assert h2_he.mu_atomic(X, Y) == pytest.approx(1 / 0.77, rel=1e-15)      # 1.299
    u_lo = h2_he.u_of_T(100.0, X, Y, T_DISS)
    u_hi = h2_he.u_of_T(5000.0, X, Y, T_DISS, rho=1e-2)     # Saha: x = 7e-8
    assert table.mu_of_u(u_lo) == pytest.approx(2.381, abs=1e-3)
    assert table.mu_of_u(u_hi, 1e-2) == pytest.approx(1.299, abs=1e-3)
    # half the latent heat supplied: half the molecules dissociated
    u_mid = h2_he.u_of_T(T_DISS, X, Y, T_DISS) + 0.5 * h2_he.latent_heat(X)
    assert 1 / table.mu_of_u(u_mid) == pytest.approx(0.5 * X * 1.5 + 0.25 * Y, rel=1e-12)
    assert table.temperature(u_mid) == T_DISS


def test_temperature_round_trip(table):
    """T(u(T)) with u from scipy's quadrature: molecular and dissociating gas (u alone),
    and atomic gas from 2001 K to 1e5 K, at a density where Saha leaves it neutral
    below 1e4 K and ionises it above (rho = 1e-2 g/cm^3: x = 0.28 at 3e4 K)."""
    rng = np.random.default_rng(3)
    T = np.concatenate([10 ** rng.uniform(0, np.log10(T_DISS), 100), [1.0, 85.4, 1999.0]])
    u = np.array([h2_he.u_of_T(t, X, Y, T_DISS) for t in T])
    err = np.max(np.abs(table.temperature(u) / T - 1))
    assert err < 1e-6, err
    T = np.concatenate([10 ** rng.uniform(np.log10(2001.0), 5, 60), [2001.0, 9.9e4]])
    u = np.array([h2_he.u_of_T(t, X, Y, T_DISS, rho=1e-2) for t in T])
    err = np.max(np.abs(table.temperature(u, 1e-2) / T - 1))
    assert err < 1e-4, err


def test_table_is_built_once():
    assert h2_he.h2_he_table(X, Y, T_DISS) is h2_he.h2_he_table(X, Y, T_DISS)


def test_a_density_whose_square_overflows_is_refused(tmp_path):
    """rho^2 beyond the float range made P/rho^2, and so the pressure force, 0 with
    only a warning; such a density (in the scene's units) stops the run in one line."""
    from mpi4py import MPI

    from parsph.engine import Simulation
    from parsph.errors import RankError
    from parsph.scene import load_scene

    def sim(rho):
        return Simulation(load_scene("box", ["initial.n=6", f"initial.rho={rho}"]),
                          comm=MPI.COMM_SELF, out_dir=tmp_path / str(rho), quiet=True)

    with pytest.raises(RankError, match="rho\\^2 in P/rho\\^2 leaves the float range"):
        sim(1e300).initialise()
    sim(1e150).initialise()  # large, but its square is a float: the run goes on
