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


def check_error(path) -> str:
    """The one line `parsph check` prints for a refused scene file (status 2, no traceback)."""
    p = subprocess.run(PARSPH + ["check", str(path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    return lines[0]


def test_non_utf8_scene_file_is_one_clear_error(tmp_path):
    path = tmp_path / "x.toml"
    path.write_bytes(b'[run]\nname = "\xff\xfe"\n[initial]\nkind="lattice"\n')
    with pytest.raises(SceneError, match=r"x.toml: not a UTF-8 text file \(byte 0xff at "
                       r"offset 14\)"):
        read_toml(path)
    junk = tmp_path / "junk.toml"
    junk.write_bytes(bytes(range(128, 256)) * 20)
    assert "not a UTF-8 text file (byte 0x80 at offset 0)" in check_error(junk)


def test_scene_file_with_a_byte_order_mark_loads(tmp_path):
    """Windows editors start UTF-8 files with a BOM: the scene reads as without it."""
    text = catalogue()["sod"].read_text()
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert read_toml(path) == base()
    assert load_scene(str(path)) == load_scene("sod")
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xef\xbb\xbfname = \"\xff\"\n")
    with pytest.raises(SceneError, match="byte 0xff at offset 11"):  # offsets count the BOM
        read_toml(bad)


@pytest.mark.parametrize("text", ["a=" + "[" * 5000 + "]" * 5000,
                                  "a=" + "{b=" * 3000 + "1" + "}" * 3000,
                                  '[initial]\nkind="lattice"\nn=' + "[" * 40 + "]" * 40])
def test_deeply_nested_toml_is_one_clear_error(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text + "\n")
    with pytest.raises(SceneError, match="deep.toml: nested too deeply"):
        read_toml(path)


def test_deeply_nested_set_value_is_one_clear_error():
    with pytest.raises(SceneError, match="--set initial.n: nested too deeply"):
        apply_overrides(base(), ["initial.n=" + "[" * 5000 + "]" * 5000])


def test_integer_beyond_pythons_digit_limit():
    """A --set integer of 5000 digits: the clean error a TOML file's long integer gets,
    not int()'s ValueError."""
    digits = "9" * 5000
    with pytest.raises(SceneError, match="--set initial.n: an integer of more than .* digits; "
                       "expected an integer of at most 63 bits") as exc:
        load_scene("box", [f"initial.n={digits}"])
    assert digits not in str(exc.value)
    p = subprocess.run(PARSPH + ["check", "box", "--set", f"initial.n={digits}"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "at most 63 bits" in p.stderr and "Traceback" not in p.stderr


def test_integer_beyond_pythons_digit_limit_in_a_file(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(f'[run]\nname = "x"\n[initial]\nkind="lattice"\nn={"9" * 5000}\n')
    assert "big.toml line 5: an integer of more than" in check_error(path)


UNITS_SCENE = """[eos]
kind="ideal"
[hydro]
[initial]
kind="lattice"
n=8
[domain]
periodic=[true,true,true]
[units]
mass={m}
length={l}
"""


@pytest.mark.parametrize("mass,length,expect", [
    ("1e-308", "1e-308", "the time unit is 0"),       # ZeroDivisionError when writing a snapshot
    ("1e308", "1e308", "the time unit sqrt(L^3 / (G M)) overflows"),  # OverflowError in check
    ("1e-320", "1.0", "overflows"),                    # G M is 0
    ("1e300", "1e-100", "unit is 0"),
    ("1e-300", "1e100", "overflows"),
    ("1e300", "1e100", "the energy unit overflows"),   # a finite time, an infinite M v^2
])
def test_units_whose_derived_units_leave_double_precision(tmp_path, mass, length, expect):
    path = tmp_path / "units.toml"
    path.write_text(UNITS_SCENE.format(m=mass, l=length))
    line = check_error(path)
    assert "units.mass" in line and "units.length" in line and expect in line, line
    assert "finite, nonzero" in line


def test_units_far_from_one_but_representable_are_accepted(tmp_path):
    path = tmp_path / "units.toml"
    path.write_text(UNITS_SCENE.format(m="1e40", l="1e20"))
    assert load_scene(str(path)).units.mass == 1e40


@pytest.mark.parametrize("name,expect", [
    ("a\u0000b", "no control characters"),
    ("line\nbreak", "no control characters"),
    ("../../esc", "without '/'"),
    ("/tmp/abs", "without '/'"),
    ("a\\b", "without '/' or '\\'"),
    ("", "must name a folder"),
    (".", "must name a folder"),
    ("..", "must name a folder"),
    ("x" * 300, "at most 200 bytes"),
    ("\u00e9" * 101, "at most 200 bytes"),  # 101 characters, 202 bytes
])
def test_run_name_must_be_a_plain_folder_name(name, expect):
    raw = base()
    raw["run"]["name"] = name
    msg = error_of(raw)
    assert msg.startswith("run.name = ") and expect in msg, msg
    assert len(msg) < 200, msg


def test_run_name_with_nul_in_a_file_is_refused_by_check(tmp_path):
    """check refuses it, instead of a run failing in the snapshot writer after making the
    run folder."""
    text = catalogue()["sod"].read_text()
    path = tmp_path / "nul.toml"
    path.write_text(text.replace('name = "sod"', 'name = "a\\u0000b"', 1))
    assert read_toml(path)["run"]["name"] == "a\0b"
    assert "run.name = 'a\\x00b': must hold no control characters" in check_error(path)


def test_run_name_plain_names_are_accepted():
    for name in ("run", "sod-512_v2", "caf\u00e9 run", "x" * 200, "...", "a.b"):
        raw = base()
        raw["run"]["name"] = name
        assert build_scene(raw).run.name == name


def test_a_table_switched_off_must_exist():
    """`--set gravty=off` (a typo) switched nothing off and said nothing."""
    from parsph.scene import load_scene

    with pytest.raises(SceneError, match="unknown table \\[gravty\\]: did you mean 'gravity'"):
        load_scene("sedov", ["gravty=off"])
    assert load_scene("evrard", ["gravity=off"]).gravity is None


def test_a_runs_scene_json_given_as_a_scene_says_how_to_read_it(tmp_path):
    from parsph.scene import load_scene

    path = tmp_path / "scene.json"
    path.write_text('{"run": {"name": "x"}}\n')
    with pytest.raises(SceneError, match="invalid TOML.*parsph.load\\(FOLDER\\).scene"):
        load_scene(str(path))


def test_a_kind_changed_alone_says_how_to_start_the_table_afresh():
    from parsph.scene import load_scene

    with pytest.raises(SceneError, match="unknown key 'jitter' in \\[initial\\].*"
                                         "--set initial=off --set initial.kind=plummer"):
        load_scene("box", ["initial.kind=plummer"])
    assert load_scene("box", ["initial=off", "initial.kind=plummer"]).initial_kind == "plummer"
