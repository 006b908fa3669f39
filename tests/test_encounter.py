"""The two-body encounter builder: the Kepler orbit it starts, the bodies it
places, the stored relaxation it reuses, and the errors it gives."""
import math

import numpy as np
import pytest
from mpi4py import MPI
from scipy.integrate import solve_ivp

from parsph.prepare import simulation
from parsph.errors import SceneError
from parsph.ics.encounter import orbit_state, time_to_pericentre
from parsph.scene import load_scene


@pytest.mark.parametrize("e", [0.5, 1.0, 1.8])
def test_orbit_state_and_time_to_pericentre(e):
    """Energy and angular momentum of the start are those of the (q, e) orbit,
    and a point-mass integration from it reaches pericentre q at the Kepler time."""
    q, d0, GM = 0.75, 2.0, 1.01  # inside the e = 0.5 apocentre 2.25
    r, v = orbit_state(q, e, d0, GM)
    assert np.linalg.norm(r) == pytest.approx(d0, rel=1e-14)
    energy = 0.5 * v @ v - GM / d0
    assert energy == pytest.approx(GM * (e - 1) / (2 * q), abs=1e-13)  # -GM / 2a
    assert np.cross(r, v)[2] == pytest.approx(math.sqrt(GM * q * (1 + e)), rel=1e-13)
    assert r @ v < 0  # approaching

    def rhs(t, y):
        return np.concatenate([y[3:], -GM * y[:3] / np.linalg.norm(y[:3]) ** 3])

    def pericentre(t, y):
        return y[:3] @ y[3:]

    pericentre.terminal, pericentre.direction = True, 1
    sol = solve_ivp(rhs, (0, 100), np.concatenate([r, v]), events=pericentre, rtol=1e-12,
                    atol=1e-14)
    t_peri = sol.t_events[0][0]
    assert t_peri == pytest.approx(time_to_pericentre(q, e, d0, GM), rel=1e-8)
    assert np.linalg.norm(sol.y_events[0][0][:3]) == pytest.approx(q, rel=1e-9)
    assert sol.y_events[0][0][0] > 0  # pericentre on +x


def encounter(sets, tmp):
    scene = load_scene("capture", ["initial.n_1=600", "initial.n_2=200", "initial.relax=0",
                                   "initial.base=lattice"] + sets)
    return simulation(scene, comm=MPI.COMM_SELF, out_dir=tmp, quiet=True), scene


def test_bodies_placed_on_the_orbit(tmp_path):
    sim, scene = encounter([], tmp_path)
    p, s = scene.initial, sim.store
    body2 = s["id"] >= p.n_1
    m, x, v = s["mass"], s["pos"], s["vel"]
    assert np.all(m[~body2] == p.mass_1 / p.n_1) and np.all(m[body2] == p.mass_2 / p.n_2)
    assert m.sum() == pytest.approx(p.mass_1 + p.mass_2, rel=1e-14)
    assert np.abs((m[:, None] * x).sum(0)).max() < 1e-15
    assert np.abs((m[:, None] * v).sum(0)).max() < 1e-15
    c1, c2 = x[~body2].mean(0), x[body2].mean(0)
    r_rel, v_rel = orbit_state(p.pericentre, p.eccentricity, p.separation, p.mass_1 + p.mass_2)
    assert np.allclose(c2 - c1, r_rel, atol=1e-13)
    assert np.allclose(v[body2].mean(0) - v[~body2].mean(0), v_rel, atol=1e-13)
    # each body is a polytrope of its own radius about its centre
    assert np.linalg.norm(x[body2] - c2, axis=1).max() < p.radius_2
    assert np.linalg.norm(x[~body2] - c1, axis=1).max() < p.radius_1
    # and each body moves rigidly
    assert np.ptp(v[body2], axis=0).max() < 1e-15


def test_relaxed_bodies_are_stored_and_reused(tmp_path, monkeypatch):
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))
    sets = ["initial.relax=0.5", "initial.n_1=300", "initial.n_2=100"]
    first, _ = encounter(sets, tmp_path / "a")
    stored = sorted((tmp_path / "cache" / "relaxed").glob("*.h5"))
    assert len(stored) == 2
    again, _ = encounter(sets, tmp_path / "b")
    for f in ("pos", "vel", "u", "mass"):
        assert np.array_equal(first.store[f], again.store[f]), f
    unrelaxed, _ = encounter(["initial.n_1=300", "initial.n_2=100"], tmp_path / "c")
    assert not np.array_equal(first.store["pos"], unrelaxed.store["pos"])


@pytest.mark.parametrize("sets,message", [
    (["initial.separation=0.5"], "must exceed initial.pericentre"),
    (["initial.eccentricity=0.5", "initial.separation=3"], "beyond the apocentre"),
    (["initial.separation=0.55", "initial.pericentre=0.1"], "start overlapping"),
])
def test_orbit_errors(tmp_path, sets, message):
    with pytest.raises(SceneError, match=message):
        encounter(sets, tmp_path)
