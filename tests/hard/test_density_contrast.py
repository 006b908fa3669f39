"""Extreme density contrast: a relaxed n = 1.5 polytrope (M = R = G = 1,
2,000 particles, relaxed for 5 dynamical times) at rest inside a hot diffuse
medium 10^4 times less dense than the star's mean density (2,000 particles
between 1.15 R and 3 R, each 400 times lighter than a star particle), followed
for 3 dynamical times sqrt(R^3 / G M).

Measured (one core: ~30 s with the relaxed star and both glasses stored, ~50 s
from an empty cache): |dE_tot_int / E| 1.5e-6 (E_tot 9e-5); the star's
half-mass radius within 0.42% of its start, its 90% radius within 1.45%; no
medium particle ever closer than 1.15 R (the gap) to the star's centre; at
t = 0 the star's SPH mean density over the medium's median density is 1.45e4;
the medium within 0.45 R of the gap keeps its density within 0.93 .. 1.25 of
its start (the outer part of the shell, bounded by vacuum, expands)."""
import re

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsph.prepare import simulation
from parsph.scene import build_scene

pytestmark = pytest.mark.hard

N_STAR = 2000
N_MEDIUM = 2000
CONTRAST = 1e4
T_END = 3.0  # dynamical times (G = M = R = 1)


def scene_raw() -> dict:
    """The tables of parsph/scenes/polytrope.toml with the embedded star."""
    return {
        "run": {"name": "density_contrast", "t_end": T_END, "output_every": 0.5},
        "domain": {"dim": 3},
        "initial": {"kind": "embedded_polytrope", "n": N_STAR, "index": 1.5, "base": "glass",
                    "relax": 5.0, "damping": 0.3, "contrast": CONTRAST, "medium_radius": 3.0,
                    "n_medium": N_MEDIUM},
        "hydro": {"n_neigh": 50},
        "eos": {"kind": "ideal", "gamma": 1.6666666666666667},
        "viscosity": {"alpha": 1.0, "beta": 2.0},
        "gravity": {"softening": "kernel", "theta": 0.5},
    }


def snapshots(path):
    """(t, fields in particle-ID order) of every snapshot of a run folder."""
    out = []
    for snap in sorted(path.glob("snap_*.h5")):
        with h5py.File(snap) as f:
            g = f["PartType0"]
            order = np.argsort(g["ParticleIDs"][...], kind="stable")
            fields = {k: g[name][...][order] for k, name in
                      (("pos", "Coordinates"), ("mass", "Masses"), ("rho", "Density"),
                       ("u", "InternalEnergy"))}
            out.append((float(f["Header"].attrs["Time"]), fields))
    return out


def test_dense_polytrope_in_diffuse_medium(tmp_path):
    sim = simulation(build_scene(scene_raw()), comm=MPI.COMM_SELF, out_dir=tmp_path,
                     quiet=True)
    sim.run()
    assert sim.t == pytest.approx(T_END)
    for f in ("pos", "vel", "u", "h", "rho"):
        assert np.all(np.isfinite(sim.store[f])), f
    assert sim.store["u"].min() > 0 and sim.store["rho"].min() > 0

    d = np.genfromtxt(tmp_path / "diagnostics.csv", delimiter=",", names=True)
    e_int = np.max(np.abs(d["E_tot_int"] / d["E_tot_int"][0] - 1))
    print(f"E_tot_int drift {e_int:.2e}, E_tot drift "
          f"{np.max(np.abs(d['E_tot'] / d['E_tot'][0] - 1)):.2e}, {len(d)} steps")
    assert e_int < 1e-5

    snaps = snapshots(tmp_path)
    assert len(snaps) == 7
    _, first = snaps[0]
    # two components of equal masses each, the medium's far lighter
    m_star, m_medium = first["mass"][:N_STAR], first["mass"][N_STAR:]
    assert np.ptp(m_star) == 0 and np.ptp(m_medium) == 0 and m_medium[0] < 0.01 * m_star[0]

    # the contrast is there at t = 0: the star's SPH mean density (its mass over
    # its SPH volume sum m / rho) over the medium's median SPH density
    rho = first["rho"]
    star_mean = m_star.sum() / np.sum(m_star / rho[:N_STAR])
    contrast = star_mean / np.median(rho[N_STAR:])
    print(f"contrast at t = 0: {contrast:.3g}")
    assert CONTRAST / 3 <= contrast <= 3 * CONTRAST

    radii, nearest, inner = [], [], []
    r_gap = None
    for t, s in snaps:
        assert np.all(np.isfinite(s["pos"])) and s["u"].min() > 0 and s["rho"].min() > 0
        centre = s["pos"][:N_STAR].mean(axis=0)
        r = np.linalg.norm(s["pos"] - centre, axis=1)
        r_star = np.sort(r[:N_STAR])
        radii.append([r_star[N_STAR // 2], r_star[int(0.9 * N_STAR)]])
        r_med = r[N_STAR:]
        nearest.append(r_med.min())
        if r_gap is None:
            r_gap = r_med.min()
        a, b = r_gap, r_gap + 0.45  # the medium next to the star: its density by counts
        inner.append(np.sum((r_med >= a) & (r_med < b)) / (b**3 - a**3))
    drift = np.abs(np.array(radii) / radii[0] - 1)
    inner = np.array(inner) / inner[0]
    print(f"half-mass radius drift {drift[:, 0].max():.4f}, 90% radius drift "
          f"{drift[:, 1].max():.4f}; nearest medium particle {min(nearest):.3f} R; "
          f"inner medium density {inner.min():.2f} .. {inner.max():.2f} of its start")
    assert drift[:, 0].max() < 0.015
    assert drift[:, 1].max() < 0.03
    # no medium particle penetrates the star, at any output
    assert min(nearest) > 0.7
    assert r_gap > 1.0
    # the default u_medium holds the medium next to the star: no pile-up, no blow-off
    assert 0.7 < inner.min() and inner.max() < 1.5


@pytest.mark.parametrize("change, message", [
    (lambda raw: raw.pop("gravity"), "needs a [gravity] table"),
    # another EOS is a star of its own hydrostatic model, which preparation solves
    (lambda raw: raw.update(eos={"kind": "isothermal", "cs": 1.0}),
     "a hydrostatic model of a star of mass 1 and radius 1 with eos.kind = 'isothermal', "
     "which is not prepared yet"),
])
def test_needs_gravity_and_a_model_of_another_eos(change, message, tmp_path, monkeypatch):
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path))
    from parsph.errors import SceneError
    from parsph.ics.embedded import EmbeddedPolytrope

    raw = scene_raw()
    change(raw)
    scene = build_scene(raw)
    with pytest.raises(SceneError, match=re.escape(message)):
        EmbeddedPolytrope.generate(scene.initial, scene)
