"""The Python face (docs/python.md): parsph.Scene, parsph.run, parsph.load, the
worked example and docs/examples/ at a reduced size, and parsph movie."""
import re
import runpy
import subprocess
import sys

import h5py
import numpy as np
import pytest

import parsph
from conftest import ROOT

EXAMPLES = ROOT / "docs" / "examples"
TINY_SOD = {"initial.n_left": 32, "run.t_end": 0.01, "run.output_every": 0.005}


def test_import_parsph_is_cheap():
    code = ("import sys, parsph; heavy = [m for m in ('mpi4py', 'h5py', 'numba', 'unyt') "
            "if m in sys.modules]; assert not heavy, heavy; print(sorted(parsph.__all__))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    for name in parsph.__all__:
        obj = getattr(parsph, name)
        assert obj.__doc__, name


def test_scene_keys_as_set(tmp_path):
    from parsph.scene import load_scene

    scene = parsph.Scene("sod", {"viscosity.alpha": 0.5}).set("integrator", "off")
    assert scene.validate() == load_scene("sod", ["viscosity.alpha=0.5", "integrator=off"])
    again = parsph.Scene(scene.write(tmp_path / "s.toml"))
    assert again == scene and again.validate() == scene.validate()
    assert scene["viscosity.beta"] == 2.0 and scene["integrator.courant"] == 0.3
    bad = {("viscosity.alpah", 1.0): "did you mean 'alpha'",
           ("viscosity.alpha", "high"): "viscosity.alpha = 'high': expected a number",
           ("run.t_end", -1.0): "run.t_end = -1.0: allowed > 0.0",
           ("hydro", "off"): "[eos] is set but [hydro] is not",
           ("viscosity", 1): "expected table.key=value or table=off",
           ("run.name", object()): "expected a number, a string"}
    for (key, value), message in bad.items():
        with pytest.raises(parsph.SceneError, match=re.escape(message)):
            scene.set(key, value)
    assert scene["viscosity.alpha"] == 0.5  # refused changes change nothing
    for key, message in (("gravity.theta", "[gravity] is off"), ("run", "expected table.key"),
                         ("visc.alpha", "did you mean 'viscosity'")):
        with pytest.raises(parsph.SceneError, match=re.escape(message)):
            scene[key]
    with pytest.raises(parsph.SceneError, match="did you mean 'noh'"):
        parsph.Scene("nho")
    with pytest.raises(parsph.SceneError, match="does not exist"):
        parsph.Scene(tmp_path / "missing.toml")
    with pytest.raises(parsph.SceneError, match="changes are a mapping"):
        parsph.Scene("sod", "viscosity.alpha=1")
    with pytest.raises(parsph.SceneError, match=r"\[run\] must be a table"):
        parsph.Scene.from_dict({"run": 1})


def test_worked_example(tmp_path, monkeypatch):
    """docs/python.md's Python blocks, in order, in an empty folder."""
    text = (ROOT / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 3
    monkeypatch.chdir(tmp_path)
    exec(compile("\n".join(blocks), "docs/python.md", "exec"), {})
    assert (tmp_path / "sod_alpha05.toml").is_file()


def _example(name: str, out, monkeypatch):
    monkeypatch.setenv("PARSPH_EXAMPLE_SIZE", "tiny")
    monkeypatch.setattr(sys, "argv", [name, str(out)])
    return runpy.run_path(str(EXAMPLES / name))["main"](out)


def test_example_sod_resolution(tmp_path, monkeypatch):
    rows = _example("sod_resolution.py", tmp_path, monkeypatch)
    (n0, l0), (n1, l1) = rows
    assert n1 > n0 and l1 < l0  # more particles, less error
    assert (tmp_path / "sod_l1.png").stat().st_size > 5000


def test_example_sedov_alpha_scan(tmp_path, monkeypatch):
    rows = _example("sedov_alpha_scan.py", tmp_path, monkeypatch)
    assert len(rows) == 2 and all(abs(r) < 0.3 and d < 0.01 for _, r, d in rows)
    assert (tmp_path / "sedov_alpha.png").stat().st_size > 5000


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    """docs/examples/capture_bound_mass.py at its tiny size: a run folder of a
    scene in msun and au, shared by the tests below."""
    out = tmp_path_factory.mktemp("capture")
    mp = pytest.MonkeyPatch()
    try:
        rows = _example("capture_bound_mass.py", out, mp)
    finally:
        mp.undo()
    return out, rows


def test_example_capture_bound_mass(capture):
    out, rows = capture
    assert len(rows) == 5 and (out / "bound_mass.png").stat().st_size > 5000
    t, m = np.array(rows).T
    assert np.all(np.diff(t) > 0) and m[0] == pytest.approx(0.01 * 1047.57, rel=1e-3)


def _same_as_h5py(snap) -> float:
    """Every field equals h5py's array; the largest relative error of cgs round trips."""
    worst = 0.0
    with h5py.File(snap.path) as f:
        assert f["Header"].attrs["Time"] == snap.time.v
        for ds in snap.fields:
            raw = f["PartType0"][ds]
            q = snap[ds]
            assert np.array_equal(q.v, raw[...]), ds
            cgs = raw[...] * raw.attrs["CGSConversionFactor"]
            back = q.in_cgs().to(q.units)
            scale = np.maximum(np.abs(cgs), 1e-300)
            worst = max(worst, float(np.max(np.abs(q.in_cgs().v - cgs) / scale)),
                        float(np.max(np.abs(back.v - q.v) / np.maximum(np.abs(q.v), 1e-300))))
    return worst


def test_load_physical_units(capture):
    folder = parsph.load(capture[0])
    assert isinstance(folder, parsph.RunFolder) and len(folder) == 5
    snap = parsph.load(folder.files[-1])
    assert _same_as_h5py(snap) < 1e-12
    assert snap.units.physical and snap.scene["units.length"] == "au"
    assert float(snap["Coordinates"].to("au")[0, 0]) == pytest.approx(snap["pos"].v[0, 0],
                                                                    rel=1e-12)
    assert float(snap["Masses"].sum().to("Msun")) == pytest.approx(1.01, rel=1e-4)
    assert float(folder.times[-1].to("yr")) == pytest.approx(0.4 / (2 * np.pi), rel=1e-3)
    e, u = folder.diagnostics["E_tot"], snap.units
    erg = e.v * u.mass_g * u.velocity_cm_s ** 2
    assert np.max(np.abs(e.to("erg").v / erg - 1)) < 1e-12


def test_load_dimensionless_and_bad_paths(tmp_path):
    folder = parsph.run(parsph.Scene("sod", TINY_SOD), out=tmp_path / "sod", quiet=True)
    snap = folder[-1]
    assert _same_as_h5py(snap) < 1e-12 and not snap.units.physical
    assert str(snap["rho"].units) == "code_mass/code_length**3"
    assert folder.scene["initial.n_left"] == 32 and folder.status["stopped"] == "end"
    with pytest.raises(parsph.ParsphError, match="did you mean 'Density'"):
        snap["Densty"]
    with pytest.raises(parsph.ParsphError, match="named by a string"):
        snap[0]
    with pytest.raises(parsph.ParsphError, match="did you mean 'E_tot'"):
        folder.diagnostics["Etot"]
    (tmp_path / "notes.txt").write_text("not a snapshot")
    (tmp_path / "empty").mkdir()
    for path, message in ((tmp_path / "nope.h5", "does not exist"),
                          (tmp_path / "notes.txt", "not an HDF5 file"),
                          (tmp_path / "sod" / "diagnostics.csv", "not an HDF5 file"),
                          (tmp_path / "empty", "is it a parsph run folder")):
        with pytest.raises(parsph.ParsphError, match=message):
            parsph.load(path)
    with pytest.raises(parsph.RunError, match="--overwrite"):
        parsph.run(parsph.Scene("sod", TINY_SOD), out=tmp_path / "sod")
    with pytest.raises(parsph.ParsphError, match="at least 1"):
        parsph.run("sod", ranks=0)


def test_mistakes_with_the_objects_are_parsph_errors(tmp_path):
    """Indexing, membership and arguments a user gets wrong end in a parsph error
    that says what was expected, not an IndexError or TypeError from inside."""
    folder = parsph.run(parsph.Scene("sod", TINY_SOD), out=tmp_path / "sod", quiet=True)
    n = len(folder)
    assert folder[-n] is folder.snapshots[0] and len(folder[:2]) == 2
    assert folder[np.int64(1)] is folder.snapshots[1]
    for i, message in ((n, f"snapshot {n} out of range"), (-n - 1, "out of range"),
                       ("x", "picked by its number"), (1.5, "picked by its number")):
        with pytest.raises(parsph.ParsphError, match=message):
            folder[i]
    diag, snap, scene = folder.diagnostics, folder[-1], parsph.Scene("box")
    assert "E_tot" in diag and "nope" not in diag and list(diag) == list(diag.columns)
    assert "Density" in snap and list(snap) == list(snap.fields) == list(snap.keys())
    assert "run.t_end" in scene and "run.nope" not in scene and "gravity.G" not in scene
    with pytest.raises(TypeError, match="not iterable"):
        list(scene)
    with pytest.raises(parsph.SceneError, match="'table.key' string"):
        scene[0]
    with pytest.raises(parsph.SceneError, match="unknown table \\[nope\\]"):
        scene.off("nope")
    with pytest.raises(parsph.SceneError, match="a catalogue name or a TOML file.s path, not a"):
        parsph.Scene(scene.validate())
    for path in (None, 5):
        with pytest.raises(parsph.ParsphError, match="the path of a snapshot or a run folder"):
            parsph.load(path)
    for kwargs, message in (({"out": ""}, "the path of the run's folder"),
                            ({"out": 5}, "the path of the run's folder"),
                            ({"overwrite": "no"}, "expected True or False")):
        with pytest.raises(parsph.ParsphError, match=message):
            parsph.run(parsph.Scene("sod", TINY_SOD), **kwargs)


def test_run_on_two_ranks_same_bits(tmp_path, capfd):
    from parsph.parallel.launch import mpirun

    if mpirun() is None:
        pytest.skip("no mpirun")
    scene = parsph.Scene("sod", TINY_SOD)
    two = parsph.run(scene, ranks=2, out=tmp_path / "two")
    assert "2 rank(s)" in capfd.readouterr().out  # the job's log passes through
    one = parsph.run(scene, out=tmp_path / "one", quiet=True)
    for ds in ("Coordinates", "Velocities", "Density", "InternalEnergy"):
        assert np.array_equal(one[-1][ds].v, two[-1][ds].v), ds


def test_progress_bar_switch(monkeypatch):
    from parsph.io.output import _bar_off

    for value, off in (("1", False), ("0", True), ("", None)):
        monkeypatch.setenv("PARSPH_PROGRESS", value)
        assert _bar_off() is off


def _cli(argv, capsys) -> tuple[int, str]:
    from parsph.cli import main

    code = main(argv)
    err = capsys.readouterr().err
    return code, err


def test_movie_of_capture(capture, capsys, tmp_path):
    from PIL import Image

    run_dir = capture[0]
    code, err = _cli(["movie", str(run_dir)], capsys)
    assert code == 0, err
    with Image.open(run_dir / "movie_column.gif") as gif:
        assert gif.n_frames == 5
    code, err = _cli(["movie", str(run_dir), "--field", "InternalEnergy", "--npix", "60",
                      "--per-frame-scale", "--out", str(tmp_path / "u.gif")], capsys)
    assert code == 0, err
    with Image.open(tmp_path / "u.gif") as gif:
        assert gif.n_frames == 5
    (tmp_path / "empty").mkdir()
    (tmp_path / "nosnaps").mkdir()
    (tmp_path / "nosnaps" / "diagnostics.csv").write_text("step,t\n0,0\n")
    for argv, message in ((["movie", str(tmp_path / "empty")], "is it a parsph run folder"),
                          (["movie", str(tmp_path / "nosnaps")], "nothing to animate"),
                          (["movie", str(run_dir), "--field", "Densty"], "did you mean"),
                          (["movie", str(run_dir), "--out", "m.avi"], "a movie is .gif or .mp4"),
                          (["movie", str(run_dir), "--fps", "0"], "--fps 0"),
                          (["movie", str(run_dir), "--extent", "1", "0", "1", "0"], "X0 < X1"),
                          (["movie", str(run_dir / "snap_0000.h5")], "not a run folder"),
                          (["plot", "column", str(run_dir)], "a folder: load() reads it")):
        code, err = _cli(argv, capsys)
        assert code == 1 and err.count("\n") == 1 and message in err, err
    from matplotlib import animation

    if not animation.writers.is_available("ffmpeg"):
        code, err = _cli(["movie", str(run_dir), "--out", str(tmp_path / "m.mp4")], capsys)
        assert code == 1 and "install it" in err and "GIF" in err, err


def test_plot_labels_in_scene_units(capture):
    from parsph.analysis import images

    snap = parsph.load(sorted(capture[0].glob("snap_*.h5"))[-1])
    pic = images.picture(snap, "column", 2, 0.0, 40, images.window([snap], 2))
    assert pic.label == "log10 column density [g cm$^{-2}$]"
    assert images.length_label(snap) == "au"
    from parsph.analysis.render import render

    code, _ = render(snap["pos"].v, snap["mass"].v, snap["h"].v, "column", 2, 0.0, 40,
                     extent=pic.extent)
    u = snap.units
    assert np.allclose(pic.img, code * u.mass_g / u.length_cm ** 2, rtol=1e-12, atol=0)


def test_stepping_past_t_end_is_a_clear_error(tmp_path):
    """A Simulation stepped by hand past run.t_end says so, instead of taking a step of 0
    and stopping as a collapsed step with a diagnostic snapshot."""
    from parsph.engine import Simulation
    from parsph.errors import RunError
    from parsph.scene import load_scene

    scene = load_scene("sod", ["initial.n_left=32", "run.t_end=0.002", "run.snapshots=false"])
    sim = Simulation(scene, out_dir=str(tmp_path), quiet=True)
    sim.run()
    assert sim.t == pytest.approx(0.002, rel=1e-12)
    with pytest.raises(RunError, match="no step is left"):
        sim.step()
    assert not list(tmp_path.glob("diagnostic_*.h5")), list(tmp_path.iterdir())
