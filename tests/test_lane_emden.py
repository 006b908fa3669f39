"""Lane-Emden solutions: analytic n = 0, 1, 5 to 1e-6, tabulated radii."""
import numpy as np
import pytest

from parsph.analysis.lane_emden import analytic, solve


@pytest.mark.parametrize("n", [0.0, 1.0])
def test_numeric_matches_analytic(n):
    le = solve(n)
    assert np.max(np.abs(le.theta - analytic(n, le.xi))) < 1e-6


def test_n5_analytic_far_out():
    # n = 5 has infinite radius: the same integration, stopped at xi = 20
    le = solve(5.0, xi_max=20.0)
    assert le.xi1 == 20.0
    assert np.max(np.abs(le.theta - analytic(5, le.xi))) < 1e-6
    assert np.max(np.abs(le.dtheta - np.gradient(analytic(5, le.xi), le.xi))) < 1e-4


def test_generator_profile_is_the_solution():
    """The polytrope generator places particles by the solver's mass fraction:
    for n = 1 the enclosed mass of the stretched lattice ball follows the
    analytic M(<r) = (sin x - x cos x) / pi with x = pi r / R."""
    from mpi4py import MPI

    from parsph.engine import Simulation
    from parsph.scene import load_scene

    sim = Simulation(load_scene("polytrope", ["initial.n=4000", "initial.index=1",
                                              "initial.base=lattice", "initial.relax=0"]),
                     comm=MPI.COMM_SELF, out_dir=None, quiet=True)
    r = np.sort(np.linalg.norm(sim.store["pos"], axis=1))
    x = np.pi * r
    exact = (np.sin(x) - x * np.cos(x)) / np.pi
    f = (np.arange(r.size) + 0.5) / r.size
    assert np.max(np.abs(exact - f)) < 1e-6


@pytest.mark.parametrize("n,xi1,dtheta1", [(1.0, np.pi, -1 / np.pi), (1.5, 3.65375, -0.20330),
                                           (3.0, 6.89685, -0.04243)])
def test_first_zero(n, xi1, dtheta1):
    # Chandrasekhar (1939) table 4
    le = solve(n)
    assert le.xi1 == pytest.approx(xi1, abs=2e-5)
    assert le.dtheta1 == pytest.approx(dtheta1, abs=2e-5)
