"""Scene validation: every error is one clear line naming the key, exit code 2."""
import subprocess
import sys

import pytest

from parsph.errors import SceneError
from parsph.scene import apply_overrides, build_scene, catalogue, load_scene, read_toml

PARSPH = [sys.executable, "-m", "parsph"]


def base():
    return read_toml(catalogue()["sod"])


def error_of(raw):
    with pytest.raises(SceneError) as exc:
        build_scene(raw)
    return str(exc.value)


def test_every_catalogue_scene_is_valid():
    for name in catalogue():
        load_scene(name)


#: the scenes the thesis's work needs (the catalogue may hold more)
REQUIRED = ("sod", "sedov", "noh", "colliding_streams", "evrard", "polytrope",
            "oscillating_polytrope", "plummer", "capture", "cloud_collapse")


def header(path) -> str:
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("# "))
    return " ".join(lines)


def test_catalogue_scenes_say_what_they_show_and_how_long_they_take():
    """Every shipped scene opens with a comment header: what it shows, and its
    measured wall time at the default resolution ("N s" or "N min", on one
    core or on 2 cores)."""
    import re

    scenes = catalogue()
    assert set(REQUIRED) <= set(scenes), sorted(set(REQUIRED) - set(scenes))
    timing = re.compile(r"\d+(\.\d+)?\s*(s|min|minutes?)\b[^.;]*\bon (one|1|2) cores?")
    for name, path in scenes.items():
        text = header(path)
        assert len(text) > 40, f"{name}: no comment header"
        assert timing.search(text), f"{name}: the header gives no run time on 1 or 2 cores"


def test_unknown_key_names_nearest():
    raw = base()
    raw["viscosity"]["alpah"] = 1.0
    msg = error_of(raw)
    assert "alpah" in msg and "did you mean 'alpha'" in msg


def test_unknown_table_names_nearest():
    raw = base()
    raw["viscosty"] = {}
    assert "did you mean '[viscosity]'" in error_of(raw).replace("'viscosity'", "'[viscosity]'")


@pytest.mark.parametrize("table,key,value,expect", [
    ("hydro", "n_neigh", 2.5, "expected an integer"),
    ("hydro", "kernel", "quintic", "one of 'cubic', 'gaussian'"),
    ("viscosity", "alpha", -1.0, ">= 0.0"),
    ("integrator", "courant", 1.5, "(0.0, 1.0]"),
    ("run", "snapshots", "yes", "expected true or false"),
    ("domain", "periodic", [True, False], "expected a list of 3"),
    # beyond 64 bits: the kernels' integers, and what a float holds
    ("hydro", "leaf_size", 10**20, "at most 63 bits"),
    ("hydro", "n_neigh", -2**63 - 1, "at most 63 bits"),
    ("viscosity", "alpha", 10**400, "expected a finite number"),
    ("viscosity", "alpha", 2**1024, "expected a finite number"),
])
def test_type_and_range_errors(table, key, value, expect):
    raw = base()
    raw.setdefault(table, {})[key] = value
    msg = error_of(raw)
    assert f"{table}.{key}" in msg and expect in msg, msg


def test_combinations():
    raw = base()
    del raw["eos"]
    assert "[hydro] needs an [eos]" in error_of(raw)
    raw = base()
    raw["initial"]["kind"] = "sedovv"
    assert "initial.kind" in error_of(raw)


def test_overrides():
    raw = apply_overrides(base(), ["viscosity.alpha=0.5", "run.name=abc", "domain.periodic=[true,false,false]"])
    s = build_scene(raw)
    assert s.viscosity.alpha == 0.5 and s.run.name == "abc"
    s = build_scene(apply_overrides(base(), ["viscosity=off"]))
    assert s.viscosity is None
    with pytest.raises(SceneError):
        apply_overrides(base(), ["viscosity"])


def test_check_cli_misspelt_key(tmp_path):
    text = catalogue()["sod"].read_text().replace("beta = 2.0", "betta = 2.0")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    p = subprocess.run(PARSPH + ["check", str(path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "betta" in lines[0] and "did you mean 'beta'" in lines[0], p.stderr
    assert "Traceback" not in p.stderr


def test_check_cli_ok_and_set_error():
    p = subprocess.run(PARSPH + ["check", "sod"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "ok" in p.stdout
    p = subprocess.run(PARSPH + ["check", "sod", "--set", "hydro.n_neigh=-3"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2 and "hydro.n_neigh = -3" in p.stderr
