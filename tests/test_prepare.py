"""Preparation above the engine: generators name the stored inputs they read,
fail with one clear line when one is missing, and ``parsph prepare`` (or
``parsph run``) makes each once and stores it atomically under the old names."""
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsph.errors import SceneError
from parsph.ics import GENERATORS, requirements
from parsph.ics.glass import GlassRequest
from parsph.ics.relax import RelaxedStarRequest
from parsph.prepare import missing, prepare
from parsph.scene import build_scene, load_scene

PARSPH = [sys.executable, "-m", "parsph"]
#: a small relaxed star: 200 particles from a 421-particle glass, 0.3 t_dyn of damping
STAR = ["initial.n=200", "initial.relax=0.3"]


def test_requirements_name_the_cache_files(tmp_path, monkeypatch):
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path))
    assert requirements(load_scene("sod", [])) == []
    assert requirements(load_scene("polytrope", ["initial.relax=0", "initial.base=lattice"])) == []
    stars = requirements(load_scene("capture", []))
    assert [type(r) for r in stars] == [RelaxedStarRequest] * 2
    # one file per relaxation scene and damping time, its name a hash of their
    # numbers to 10 digits: the Lane-Emden K's last bits differ between scipy
    # versions (the full-precision hash gave other names on another machine)
    assert [r.path.name for r in stars] == ["polytrope_4000_d88e9b80b83d41da.h5",
                                            "polytrope_1000_4f736c54df1cf810.h5"]
    assert all(r.path.parent == tmp_path / "relaxed" for r in stars)
    assert len({*stars, *stars}) == 2  # hashable, equal when equal
    # block steps do not relax (global steps do): the same stored stars with them
    block = requirements(load_scene("capture", ["integrator.block_levels=3",
                                                "integrator.block_ratio=2"]))
    assert [r.path for r in block] == [r.path for r in stars]
    # a relaxation scene needs the glass its ball is cut from
    inner = requirements(build_scene(stars[0].raw))
    assert inner == [GlassRequest(math.ceil(4000 * 6 / math.pi * 1.1), 50, 1)]
    assert inner[0].path == tmp_path / "glass" / "glass_8404_nn50_seed1.h5"


def test_generation_without_preparation_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path))
    scene = load_scene("polytrope", STAR)
    with pytest.raises(SceneError, match=r"relaxed polytrope of 200 particles.*not prepared "
                                         r"yet.*parsph prepare SCENE"):
        GENERATORS["polytrope"].generate(scene.initial, scene)
    scene = load_scene("sedov", ["initial.n=8", "initial.base=glass"])
    with pytest.raises(SceneError, match=r"a glass of 512 particles.*not prepared yet"):
        GENERATORS["sedov"].generate(scene.initial, scene)
    # from the command line: exit code 2 and one line, no traceback
    p = subprocess.run(PARSPH + ["run", "polytrope", "--no-prepare", "--out", str(tmp_path / "r")]
                       + [a for s in STAR for a in ("--set", s)],
                       capture_output=True, text=True, timeout=300,
                       env=dict(__import__("os").environ, PARSPH_CACHE=str(tmp_path)))
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("parsph: error: initial conditions need a "
                                                   "relaxed polytrope of 200 particles"), p.stderr
    assert "Traceback" not in p.stderr


def test_prepare_command_makes_each_input_once(tmp_path):
    env = dict(__import__("os").environ, PARSPH_CACHE=str(tmp_path))
    args = PARSPH + ["prepare", "polytrope"] + [a for s in STAR for a in ("--set", s)]
    p = subprocess.run(args, capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stderr
    assert "prepared" in p.stdout
    # the glass first (the star's relaxation starts from it), then the star
    assert p.stderr.index("relaxing a glass of 421 particles") < \
        p.stderr.index("relaxing a relaxed polytrope of 200 particles")
    files = sorted(f.relative_to(tmp_path).as_posix() for f in tmp_path.rglob("*") if f.is_file())
    assert len(files) == 2 and files[0] == "glass/glass_421_nn50_seed1.h5", files
    assert files[1].startswith("relaxed/polytrope_200_")  # and no temporary file is left
    with h5py.File(tmp_path / files[1]) as f:
        assert f["Coordinates"].shape == (200, 3) and f["Density"].shape == (200,)
        assert f.attrs["steps"] == f["VirialHistory"].shape[0] - 1 > 0
    with h5py.File(tmp_path / files[0]) as f:
        assert f["Coordinates"].shape == (421, 3) and f.attrs["density_noise"] < 0.02
    # prepared: a second call relaxes nothing, and a run needs no preparation
    again = subprocess.run(args, capture_output=True, text=True, timeout=300, env=env)
    assert again.returncode == 0 and "relaxing" not in again.stderr, again.stderr
    run = subprocess.run(PARSPH + ["run", "polytrope", "--no-prepare", "--quiet", "--out",
                                   str(tmp_path / "run"), "--set", "run.max_steps=1",
                                   "--set", "run.snapshots=false"]
                         + [a for s in STAR for a in ("--set", s)],
                         capture_output=True, text=True, timeout=300, env=env)
    assert run.returncode == 0, run.stderr
    # what the CLI stored is what an in-process preparation reads
    import os
    os.environ["PARSPH_CACHE"] = str(tmp_path)
    try:
        scene = load_scene("polytrope", STAR)
        assert missing(scene) == []
        prepare(scene, MPI.COMM_SELF)  # nothing to do
        star = GENERATORS["polytrope"].generate(scene.initial, scene)
        with h5py.File(tmp_path / files[1]) as f:
            assert np.array_equal(star["pos"], f["Coordinates"][...])
    finally:
        del os.environ["PARSPH_CACHE"]


def test_a_failed_preparation_says_which_input(tmp_path, monkeypatch):
    """A star too small for its neighbour number fails in its glass ball: the
    error names the chain of inputs, not only the glass scene's complaint."""
    from parsph.errors import ParsphError

    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path))
    with pytest.raises(ParsphError) as err:
        prepare(load_scene("polytrope", ["initial.n=10"]), MPI.COMM_SELF)
    text = str(err.value)
    assert text.startswith("preparing a relaxed polytrope of 10 particles")
    assert "preparing a glass of 22 particles" in text and "kernel support" in text
    assert not list(tmp_path.rglob("*.h5"))  # nothing half made is left in the cache
