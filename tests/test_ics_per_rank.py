"""Every generator makes any rank's share alone: the shares of P ranks,
concatenated, are bit for bit the whole set, for every kind and every P; and a
share costs memory in proportion to its rows, not to the whole set."""
import tracemalloc

import h5py
import numpy as np
import pytest

from parsph.ics import GENERATORS, requirements
from parsph.ics.glass import GlassRequest, write_glass
from parsph.ics.relax import RelaxedStarRequest, write_relaxed
from parsph.ics.share import Share
from parsph.scene import build_scene, load_scene
from parsph.scene.load import read_toml, resolve

#: small scenes, at least one per kind (and the glass and relaxed variants of the balls)
CASES = {
    "shock_tube": [("sod", []), ("sod3d", [])],
    "sedov": [("sedov", ["initial.n=8"]), ("sedov", ["initial.n=8", "initial.base=glass"])],
    "colliding_streams": [("colliding_streams", [])],
    "lattice": [("box", ["initial.n=9", "initial.v_rms=0.1"])],
    "random_sphere": [("sphere", ["initial.n=301"])],
    "noh": [("noh", ["initial.n=517"])],
    "random_box": [("box", {"kind": "random_box", "n": 333})],
    "glass": [("box", {"kind": "glass", "n": 333})],
    "evrard": [("evrard", ["initial.n=501"]), ("evrard", ["initial.n=501", "initial.base=glass"])],
    "plummer": [("plummer", ["initial.n=499"])],
    "polytrope": [("polytrope", ["initial.n=403", "initial.relax=0", "initial.base=lattice"]),
                  ("polytrope", ["initial.n=403", "initial.relax=0", "initial.base=glass",
                                 "initial.breathe=0.1"]),
                  ("polytrope", ["initial.n=403", "initial.relax=1"])],
    "rotating_cloud": [("cloud_collapse", ["initial.n=503"]),
                       ("cloud_collapse", ["initial.n=503", "initial.base=glass"])],
    "encounter": [("capture", ["initial.n_1=301", "initial.n_2=101", "initial.relax=0",
                               "initial.base=lattice"]),
                  ("capture", ["initial.n_1=301", "initial.n_2=101"])],
    "embedded_polytrope": [("embedded_polytrope", ["initial.n=201", "initial.n_medium=303",
                                                   "initial.relax=0", "initial.base=lattice"])],
    "file": [("file", None)],
}


def test_every_kind_is_covered():
    assert set(CASES) == set(GENERATORS)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))
    return tmp_path


def fake_inputs(scene) -> None:
    """Stand-ins for the stored glasses and relaxed stars (random points: what is
    tested is how they are read, not how they were relaxed); repeated, since a
    requirement may appear only once the previous ones are stored."""
    rng = np.random.default_rng(7)
    for _ in range(3):
        for req in requirements(scene):
            if req.path.exists():
                continue
            if isinstance(req, GlassRequest):
                write_glass(req.path, rng.uniform(size=(req.n, 3)), [0.1])
            elif isinstance(req, RelaxedStarRequest):
                n = req.raw["initial"]["n"]
                pos = rng.normal(size=(n, 3)) * 0.3
                write_relaxed(req, {"pos": pos, "rho": rng.uniform(0.5, 2.0, n),
                                    "history": [0.0], "steps": 0})


def ics_file(path) -> None:
    rng = np.random.default_rng(3)
    n = 257
    with h5py.File(path, "w") as f:
        g = f.create_group("PartType0")
        g["Coordinates"] = rng.uniform(size=(n, 3))
        g["Velocities"] = rng.normal(size=(n, 3))
        g["Masses"] = np.full(n, 1.0 / n)
        g["InternalEnergy"] = rng.uniform(1.0, 2.0, n)
        g["ParticleIDs"] = rng.permutation(10 * n)[:n]


def make_scene(name: str, sets, tmp_path):
    if name == "file":
        ics_file(tmp_path / "ics.h5")
        return file_scene(tmp_path / "ics.h5")
    if isinstance(sets, dict):
        raw = read_toml(resolve(name))
        raw["initial"] = dict(sets)
        return build_scene(raw)
    return load_scene(name, sets)


def file_scene(path):
    raw = read_toml(resolve("box"))
    raw["initial"] = {"kind": "file", "file": str(path)}
    return build_scene(raw)


def generate(scene, share=Share(0, 1)) -> dict:
    return GENERATORS[scene.initial_kind].generate(scene.initial, scene, share)


@pytest.mark.parametrize("kind,case", [(k, i) for k in CASES for i in range(len(CASES[k]))])
def test_shares_are_the_whole_set(kind, case, cache):
    name, sets = CASES[kind][case]
    scene = make_scene(name, sets, cache)
    assert scene.initial_kind == kind
    fake_inputs(scene)
    whole = generate(scene)
    n = whole["pos"].shape[0]
    assert n > 100 and {"pos", "vel", "mass", "id"} <= set(whole)
    assert all(v.shape[0] == n for v in whole.values())
    if kind != "file":
        assert np.array_equal(whole["id"], np.arange(n))
    assert np.all(np.isfinite(whole["pos"]))
    for size in (2, 3, 4):
        parts = [generate(scene, Share(r, size)) for r in range(size)]
        assert [p["pos"].shape[0] for p in parts] == \
            [(r + 1) * n // size - r * n // size for r in range(size)]
        for k, v in whole.items():
            joined = np.concatenate([p[k] for p in parts])
            assert joined.dtype == v.dtype and np.array_equal(joined, v), (k, size)


def test_stretched_ball_is_radius_ordered(cache):
    """The ball's index is its radius rank: the stretched k-th particle lands at
    the radius of mass fraction (k + 1/2) / n (Evrard: r = R sqrt(f))."""
    scene = load_scene("evrard", ["initial.n=2000"])
    out = generate(scene, Share(1, 3))
    f = (out["id"] + 0.5) / 2000
    assert np.allclose(np.linalg.norm(out["pos"], axis=1), np.sqrt(f), rtol=1e-12, atol=0)


def _peak(scene, share) -> int:
    generate(scene, share)  # tables and caches made once, outside the measurement
    tracemalloc.start()
    try:
        generate(scene, share)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("name,sets", [("box", ["initial.n=40", "initial.v_rms=0.1"]),
                                       ("noh", ["initial.n=60000"]),
                                       ("sphere", ["initial.n=60000"])])
def test_a_share_costs_memory_by_its_rows(name, sets, cache):
    scene = load_scene(name, sets)
    whole, quarter = _peak(scene, Share(0, 1)), _peak(scene, Share(0, 4))
    assert quarter < 0.4 * whole, (quarter, whole)


def test_glass_ball_rows_are_the_whole_ball_sorted(cache):
    """The glass ball by index (two passes over the file) gives, for any rows, the
    bits of the whole cube cut and sorted at once (the earlier algorithm), and a
    share of it holds only its rows."""
    from parsph.ics.glass_ball import glass_ball, glass_ball_request

    n = 5000
    req = glass_ball_request(n, 3)
    rng = np.random.default_rng(11)
    write_glass(req.path, rng.uniform(size=(req.n, 3)), [0.1])
    with h5py.File(req.path, "r") as f:
        cube = f["Coordinates"][...] - 0.5
    r = np.linalg.norm(cube, axis=1)
    order = np.argsort(r, kind="stable")[:n]
    whole = cube[order] / r[order[-1]] * (1.0 - 0.5 / n ** (1 / 3))
    assert np.array_equal(glass_ball(n, 3), whole)
    for lo, hi in ((0, 1), (1234, 2500), (4999, 5000), (3000, 3000)):
        assert np.array_equal(glass_ball(n, 3, lo, hi), whole[lo:hi]), (lo, hi)


def test_a_glass_ball_share_costs_memory_by_its_rows(cache, monkeypatch):
    import parsph.ics.glass_ball as gb

    n = 60000
    req = gb.glass_ball_request(n, 1)
    write_glass(req.path, np.random.default_rng(5).uniform(size=(req.n, 3)), [0.1])
    monkeypatch.setattr(gb, "CHUNK", 4096)  # chunks well below the cube's 126,000 points

    def peak(lo, hi):
        tracemalloc.start()
        try:
            gb.glass_ball(n, 1, lo, hi)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    whole, quarter = peak(0, n), peak(0, n // 4)
    assert quarter < 0.4 * whole, (quarter, whole)
