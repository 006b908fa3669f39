"""Lane-Emden solutions: analytic n = 0, 1, 5 to 1e-6, tabulated radii."""
import numpy as np
import pytest

from parsph.analysis.lane_emden import analytic, solve


@pytest.mark.parametrize("n", [0.0, 1.0])
def test_numeric_matches_analytic(n):
    le = solve(n)
    assert np.max(np.abs(le.theta - analytic(n, le.xi))) < 1e-6


def test_n5_analytic_far_out():
    # n = 5 has infinite radius: compare the ODE solution on a finite range
    from scipy.integrate import solve_ivp
    xi = np.linspace(1e-6, 20, 400)
    sol = solve_ivp(lambda x, y: [y[1], -max(y[0], 0) ** 5 - 2 * y[1] / x], (1e-6, 20),
                    [1.0, -1e-6 / 3], t_eval=xi, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(sol.y[0] - analytic(5, xi))) < 1e-6


@pytest.mark.parametrize("n,xi1,dtheta1", [(1.0, np.pi, -1 / np.pi), (1.5, 3.65375, -0.20330),
                                           (3.0, 6.89685, -0.04243)])
def test_first_zero(n, xi1, dtheta1):
    # Chandrasekhar (1939) table 4
    le = solve(n)
    assert le.xi1 == pytest.approx(xi1, abs=2e-5)
    assert le.dtheta1 == pytest.approx(dtheta1, abs=2e-5)
