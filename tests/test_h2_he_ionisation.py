"""The hydrogen-helium EOS above the dissociation plateau: Saha ionisation of H
and He, its 2D tables in (rho, u), and the table edges."""
import math

import numpy as np
import pytest

from parsph.physics import h2_he
from parsph.physics.ionisation import ionised_state, solve_temperature, thermo
from parsph.units import K_B, M_H

X, Y, T_DISS = 0.7, 0.28, 2000.0
MU_FULL = 1.0 / (2 * X + 0.75 * Y)   # 0.62112


@pytest.fixture(scope="module")
def table():
    return h2_he.h2_he_table(X, Y, T_DISS)


def u_at(rho, T):
    """u of the model at (rho, T), from the Saha solver (not the tables)."""
    return h2_he.u_of_T(T, X, Y, T_DISS, rho=rho)


#: partly ionised states: H half ionised, He+ onset, He++ onset, and a dense one
PARTLY = [(1e-10, 1e4), (1e-6, 1.5e4), (1e-3, 3e4), (1e-8, 4e4), (1e-2, 2e5)]


@pytest.mark.parametrize("rho,T", PARTLY)
def test_saha_derivatives_and_thermodynamic_consistency(rho, T):
    """The implicit derivatives against central differences of the solver, and the
    identity (du/dln rho)_T = (P/rho)(1 - chi_T) that a consistent u must obey."""
    s = ionised_state(rho, T, X, Y)
    d = 1e-5
    up, dn = (ionised_state(rho, T * math.exp(k * d), X, Y) for k in (1, -1))
    assert (up["w"] - dn["w"]) / (2 * d) == pytest.approx(s["w_T"], rel=1e-7)
    assert math.log(up["prho"] / dn["prho"]) / (2 * d) == pytest.approx(s["chi_T"], rel=1e-7)
    up, dn = (ionised_state(rho * math.exp(k * d), T, X, Y) for k in (1, -1))
    assert (up["w"] - dn["w"]) / (2 * d) == pytest.approx(s["w_rho"], abs=1e-8 * s["w"])
    assert 1 + math.log(up["prho"] / dn["prho"]) / (2 * d) == pytest.approx(s["chi_rho"],
                                                                             abs=1e-8)
    assert s["w_rho"] == pytest.approx(s["prho"] * (1 - s["chi_T"]), rel=1e-10)
    # and with it the textbook form of Gamma_1
    g = s["chi_rho"] + s["chi_T"] ** 2 * s["prho"] / s["w_T"]
    assert s["gamma1"] == pytest.approx(g, rel=1e-12)


@pytest.mark.parametrize("rho,T", PARTLY)
def test_gamma1_along_an_adiabat_of_the_model(table, rho, T):
    """Gamma_1 = d ln P / d ln rho along du = (P / rho^2) drho, by central differences
    of states solved from (rho, u) directly: the analytic value to 1e-7, the
    tables' to their accuracy."""
    u = u_at(rho, T)
    prho = float(ionised_state(rho, T, X, Y)["prho"])
    d = 1e-4

    def ln_p(k):
        # u(rho e^kd) = u + k d P/rho + O(d^2), the same O(d^2) both sides: it cancels
        r, w = rho * math.exp(k * d), u + k * d * prho - table.u_shift
        t, s = solve_temperature(r, w, X, Y, T_DISS, T, 1.0)
        return math.log(r * s[3])

    fd = (ln_p(1) - ln_p(-1)) / (2 * d)
    exact = thermo(rho, T, X, Y, 1.0)[4]
    assert exact == pytest.approx(fd, abs=1e-7)
    _, _, _, g = h2_he.h2_he_state(rho, np.array([u]), table)
    assert g[0] == pytest.approx(fd, abs=2e-3)
    assert 1.1 < exact < 1.63   # below 5/3: ionisation absorbs part of the compression work


@pytest.mark.parametrize("rho", [1e-6, 1e-2])
def test_fully_ionised_at_1e7_kelvin(table, rho):
    u = u_at(rho, 1e7)
    T, mu, prho, g = h2_he.h2_he_state(rho, np.array([u]), table)
    assert T[0] == pytest.approx(1e7, rel=1e-4)
    assert mu[0] == pytest.approx(MU_FULL, rel=1e-3)
    P, c = h2_he.pressure_h2_he(np.array([rho]), np.array([u]), table)
    assert P[0] == pytest.approx(rho * K_B * 1e7 / (MU_FULL * M_H), rel=1e-3)
    assert g[0] == pytest.approx(5.0 / 3.0, abs=1e-4)
    assert c[0] == pytest.approx(math.sqrt(5.0 / 3.0 * P[0] / rho), rel=1e-4)


@pytest.mark.parametrize("rho", [1e-18, 1e-14, 1e-10, 1e-6, 1e-2, 1e2])
def test_T_and_P_keep_rising_with_u(table, rho):
    """From inside the plateau to the top of the table T and P rise monotonically
    (T = T_diss on the plateau), continuous where the ionising table takes over."""
    u = table.u[-1] * np.logspace(-0.2, 3.9, 20001)
    T, mu, prho, _ = h2_he.h2_he_state(rho, u, table)
    assert np.all(np.diff(T) >= 0) and np.all(np.diff(prho) > 0)
    assert T[-1] > 5e7
    end = np.array([table.u[-1], table.u[-1] * (1 + 1e-12)])
    T, mu, prho, _ = h2_he.h2_he_state(rho, end, table)
    assert abs(T[1] / T[0] - 1) < 1e-8 and abs(prho[1] / prho[0] - 1) < 1e-8
    assert mu[0] == pytest.approx(h2_he.mu_atomic(X, Y), rel=1e-12)


def test_reproduces_the_neutral_tables_where_ionisation_is_negligible(table):
    """Above T_diss the old tables had T = T_diss + (u - u_end) / c_v,atomic, mu = 1.299.
    Wherever Saha leaves x < 1e-9 (T <= 3000 K from 1.4e-8 g/cm^3, <= 4000 K from
    1e-2, <= 5000 K from 40), so that the ionisation energy is below 1e-7 of u,
    the new tables give the same T and mu to 1e-7."""
    cv = h2_he.cv_atomic(X, Y)
    n = 0
    for rho in 10.0 ** np.arange(-18, 2.5, 0.5):
        for T in np.linspace(2100.0, 5000.0, 30):
            if ionised_state(rho, T, X, Y)["x"] > 1e-9:
                continue
            u = table.u[-1] + cv * (T - T_DISS)
            t, mu, _, _ = h2_he.h2_he_state(rho, np.array([u]), table)
            assert abs(t[0] / T - 1) < 1e-7 and abs(mu[0] / h2_he.mu_atomic(X, Y) - 1) < 1e-7
            n += 1
    assert n > 250


def test_tables_against_the_direct_solution(table):
    """The interpolated tables against the solver at random (rho, u), 2000 points:
    the worst cells lie at the onset of hydrogen ionisation at the lowest densities."""
    rng = np.random.default_rng(7)
    n = 2000
    rho = 10 ** rng.uniform(-18, 2, n)
    w = np.exp(table.ln_w0 + rng.uniform(0, 1, n) * (table.ln_T.shape[1] - 1) * table.d_ln_w)
    T, mu, prho, g = h2_he.h2_he_state(rho, table.u_shift + w, table)
    exact = [solve_temperature(r, x, X, Y, T_DISS, T_DISS, 1.0) for r, x in zip(rho, w)]
    eT = np.abs(T / np.array([e[0] for e in exact]) - 1)
    eP = np.abs(prho / np.array([e[1][3] for e in exact]) - 1)
    eg = np.abs(g - np.array([e[1][4] for e in exact]))
    print(f"T {eT.max():.2e} (median {np.median(eT):.1e}), P {eP.max():.2e} "
          f"({np.median(eP):.1e}), Gamma_1 {eg.max():.2e} ({np.median(eg):.1e})")
    assert eT.max() < 3e-4 and np.median(eT) < 1e-7
    assert eP.max() < 2e-4 and np.median(eP) < 1e-7
    assert eg.max() < 3e-3 and np.median(eg) < 1e-7


def test_off_the_tables_is_an_error_naming_the_particle(table):
    u_hot = u_at(1e-6, 1e4)
    u_cold = h2_he.u_of_T(300.0, X, Y, T_DISS)
    ids = np.array([7, 8, 9])
    # below the plateau's end the gas does not depend on rho: any density will do
    h2_he.h2_he_state(np.array([1e-30, 1e-6, 1e5]), np.full(3, u_cold), table, ids)
    # the same u at 1e-19 g/cm^3: cooler, the energy went into ionisation
    T = solve_temperature(1e-19, u_hot - table.u_shift, X, Y, T_DISS, T_DISS, 1.0)[0]
    assert T == pytest.approx(3775.0, abs=1.0)
    with pytest.raises(h2_he.OutOfTableError, match=r"particle ID 8 .*rho = 1e-19 g/cm\^3.*"
                                                    f"T = {T:.4g} K"):
        h2_he.h2_he_state(np.array([1e-6, 1e-19, 1e-6]), np.full(3, u_hot), table, ids)
    u_top = u_at(1e-6, 1.2e8)
    with pytest.raises(h2_he.OutOfTableError, match=r"particle index 1 .*T = 1\.2\d*e\+08 K"):
        h2_he.h2_he_state(1e-6, np.array([u_hot, u_top]), table)
    with pytest.raises(h2_he.OutOfTableError, match="particle index 0"):
        h2_he.pressure_h2_he(np.array([1.0]), np.array([np.nan]), table)
    # 1e8 K itself is inside at every density
    h2_he.h2_he_state(np.array([1e-18, 1e2]), np.array([u_at(1e-18, 0.98e8),
                                                        u_at(1e2, 0.98e8)]), table)


def test_a_crossover_where_saha_would_already_ionise_is_refused():
    """The molecular and dissociating gas is neutral by assumption; at 3500 K and
    1e-18 g/cm^3 Saha ionises 0.56% of the hydrogen (0.47% of all electrons free), so
    such a T_diss is refused."""
    from parsph.errors import SceneError

    assert ionised_state(1e-18, 3500.0, X, Y)["x"] == pytest.approx(5.6e-3, rel=0.01)
    with pytest.raises(SceneError, match=r"eos.T_diss = 3500 K: .* 0.0047 of the electrons"):
        h2_he.h2_he_table(X, Y, 3500.0)


def test_internal_energy_inverts_the_temperature(table):
    """u(rho, T) for models given by T: the quadrature's u below T_diss, the Saha
    state's above, and T(rho, u(rho, T)) = T."""
    rng = np.random.default_rng(11)
    rho = 10 ** rng.uniform(-18, 2, 300)
    T = 10 ** rng.uniform(0, 7.9, 300)
    u = h2_he.internal_energy_h2_he(rho, T, table)
    for k in rng.integers(0, 300, 12):
        ref = h2_he.u_of_T(T[k], X, Y, T_DISS, rho=rho[k] if T[k] > T_DISS else None)
        assert u[k] == pytest.approx(ref, rel=1e-6)
    back, _ = h2_he.temperature_h2_he(rho, u, table)
    assert np.max(np.abs(back / T - 1)) < 3e-4
    assert h2_he.internal_energy_h2_he(1.0, T_DISS, table) == pytest.approx(
        h2_he.u_of_T(T_DISS, X, Y, T_DISS), rel=1e-12)
