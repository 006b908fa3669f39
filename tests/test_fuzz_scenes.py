"""Mutated catalogue scenes through the CLI: whatever a scene file says, a run
ends with exit status 0 (done), 2 (a scene error) or 3 (the run cannot go on),
as one line, never a traceback, and every snapshot it wrote reads back.

The scenes are catalogue scenes at a few hundred particles, three steps, with
one or two keys set to extreme, zero, negative, wrong-typed or empty values,
removed, or whole tables replaced by scalars or removed. A fixed seed makes the
set the same every time."""
import math
import random
import re
import typing

import h5py
import numpy as np
import pytest

from parsph.cli import main
from parsph.ics import GENERATORS
from parsph.params import fields_of
from parsph.scene import catalogue
from parsph.scene.load import read_toml
from parsph.scene.tables import TABLES

#: the one line of an error: met by every rank, or by one rank alone (a RankError)
ERROR_LINE = re.compile(r"parsph: error( \(rank \d+\))?: ")

#: catalogue scenes that start from no stored glass or star, with their sizes cut
SMALL = {
    "box": {"n": 6}, "colliding_streams": {"n": 24}, "evrard": {"n": 300},
    "noh": {"n": 300}, "plummer": {"n": 300}, "sedov": {"n": 6}, "sod": {"n_left": 32},
    "sphere": {"n": 300}, "cloud_collapse": {"n": 300},
}
#: keys whose huge values would only make a huge run (particle and neighbour counts)
COUNTS = ("n", "n_left", "n_1", "n_2", "n_medium", "n_neigh", "max_steps")
#: values of the right type at the edges of the range
EXTREME = {int: [0, -1, 1, 2, 10**18], float: [0.0, -1.0, 1e-300, -1e-300, 1e300, -1e300],
           str: ["", "x"], bool: [True, False]}
#: values of some type
ODD = [0, 0.0, -1, -2.5, 1e-300, 1e300, 10**18, math.inf, math.nan, True, "x", "", [],
       [1, 2], [0.0, 0.0, 0.0], [1e300, 1e300, 1e300], [-1.0, -1.0, -1.0], {}, {"a": 1}, 1.5]
N_CASES = 64
SEED = 20240518


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"


def toml_text(doc: dict) -> str:
    lines = [f"{k} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for table, body in doc.items():
        if isinstance(body, dict):
            lines.append(f"[{table}]")
            lines += [f"{k} = {toml_value(v)}" for k, v in body.items()]
    return "\n".join(lines) + "\n"


def params_of(doc: dict, table: str) -> dict:
    """The parameters (name: type) a table may hold."""
    if table != "initial":
        return {k: typing.get_type_hints(TABLES[table])[k] for k in fields_of(TABLES[table])}
    body = doc.get("initial")
    kind = body.get("kind") if isinstance(body, dict) else None
    cls = GENERATORS.get(kind) if isinstance(kind, str) else None
    found = typing.get_type_hints(cls.Params) if cls else {}
    return {k: found[k] for k in fields_of(cls.Params)} | {"kind": str} if cls else {"kind": str}


def values_for(key: str, tp) -> list:
    """Values of the key's type at the edges of its range (empty for other types)."""
    if typing.get_origin(tp) is tuple:
        base = typing.get_args(tp)[0]
        pool = [[v] * 3 for v in EXTREME.get(base, [])] + [[1.0, 2.0], []]
    else:
        pool = EXTREME.get(tp, [])
    if key in COUNTS:  # huge counts only make huge runs; max_steps keeps runs short
        pool = [v for v in pool if isinstance(v, bool) or not isinstance(v, int)
                or (v < 10**4 and (key != "max_steps" or v < 0))]
    return pool


def mutate(doc: dict, rng: random.Random) -> str:
    """One random change of the document; returns what it did."""
    table = rng.choice(sorted(set(TABLES) | {"initial"}))
    what = rng.random()
    if what < 0.05:
        doc.pop(table, None)
        return f"remove [{table}]"
    if what < 0.1:
        doc[table] = rng.choice([3, "x", [1], True])
        return f"[{table}] = {doc[table]!r}"
    if not isinstance(doc.get(table), dict):
        doc[table] = {}
    body = doc[table]
    if what < 0.2 and body:
        key = rng.choice(sorted(body))
        del body[key]
        return f"remove {table}.{key}"
    params = params_of(doc, table)
    key = rng.choice(sorted(params))
    pool = values_for(key, params[key])
    if what < 0.4 or not pool:
        pool = [v for v in ODD if key not in COUNTS or not isinstance(v, (int, float))
                or isinstance(v, bool) or abs(v) < 10**4]
    body[key] = rng.choice(pool)
    return f"{table}.{key} = {body[key]!r}"


def cases() -> list[tuple[str, dict, list[str]]]:
    rng = random.Random(SEED)
    cat = catalogue()
    out = []
    for _ in range(N_CASES):
        name = rng.choice(sorted(SMALL))
        doc = read_toml(cat[name])
        doc["initial"].update(SMALL[name])
        doc["run"].update({"max_steps": 3, "output_every_steps": 1, "log_every": 1})
        done = [mutate(doc, rng) for _ in range(rng.choice((1, 1, 2)))]
        out.append((name, doc, done))
    return out


def run_cli(tmp_path, capsys, scene: dict | str, sets=()) -> tuple[int, str]:
    path = scene
    if isinstance(scene, dict):
        path = tmp_path / "scene.toml"
        path.write_text(toml_text(scene))
    args = ["run", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-prepare"]
    rc = main(args + [x for s in sets for x in ("--set", s)])
    return rc, capsys.readouterr().err.strip()


@pytest.mark.parametrize("scene, sets, message", [
    # before: ZeroDivisionError in the initial conditions' u = P / ((gamma - 1) rho)
    ("sod", ["eos.gamma=1.0"], "eos.gamma = 1: kind = 'ideal' needs gamma > 1 "
                               "(u = P / ((gamma - 1) rho))"),
    # before: TypeError (unhashable dict) looking the kind up
    ({"run": {"name": "k"}, "initial": {"kind": {}}, "gravity": {}},
     [], "initial.kind = {}: allowed one of 'colliding_streams', "),
    # before: OverflowError formatting a count beyond a float's range
    ("colliding_streams", ["initial.n=24", "domain.box_hi=[0.5,1e300,1e300]"],
     "a lattice of 24 x ~4e301 x ~4e301 = ~5e604 particles is beyond the 1e11 a run can hold"),
    # before: the message cut at the ': ' inside the value's repr
    ("sod", ["units.length={a = 1}"], "units.length = {'a': 1}: expected a string or "
                                      "expected a number"),
])
def test_scene_errors_are_one_line(tmp_path, capsys, scene, sets, message):
    rc, err = run_cli(tmp_path, capsys, scene, sets)
    print(err)
    assert rc == 2 and "Traceback" not in err and len(err.splitlines()) == 1
    assert err.startswith("parsph: error: " + message)


def test_wide_sedov_injection_kernel_gives_finite_energies():
    """initial.h_inject = 1e300: the kernel weights underflowed to 0, u = 0/0 =
    NaN, and the first step's neighbour search never ended; now the energy is
    spread evenly (the kernel is flat over the box) and sums to E."""
    from parsph.scene import load_scene
    scene = load_scene("sedov", ["initial.n=6", "initial.h_inject=1e300"])
    out = GENERATORS["sedov"].generate(scene.initial, scene)
    thermal = out["mass"] * (out["u"] - scene.initial.u_ambient)
    print(f"u: {out['u'].min():.6e} ... {out['u'].max():.6e}, E = {thermal.sum():.15f}")
    assert np.all(np.isfinite(out["u"]))
    assert thermal.sum() == pytest.approx(1.0, rel=1e-12)
    assert np.ptp(thermal) < 1e-12 * thermal.max()


def test_non_finite_initial_state_stops_before_the_first_step(tmp_path):
    """initial.radius = 1e300: h = inf at t = 0. The run went on into a first
    step whose neighbour search never ended on the drifted NaN positions; now it
    stops at t = 0 with the diagnosis of the first non-finite field."""
    from mpi4py import MPI

    from parsph.engine import Simulation
    from parsph.errors import RunError
    from parsph.scene import load_scene
    scene = load_scene("sphere", ["initial.n=300", "initial.radius=1e300"])
    sim = Simulation(scene, comm=MPI.COMM_SELF, out_dir=tmp_path, quiet=True)
    with pytest.raises(RunError) as exc:
        sim.initialise()
    print(exc.value)
    assert "non-finite values in field 'h' of 300 particle(s) after step 0" in str(exc.value)


@pytest.mark.slow
def test_mutated_scenes_end_in_one_line(tmp_path, monkeypatch, capsys):
    """64 mutated scenes (with this seed 16 run their three steps, the others stop
    with a scene error), in-process through the CLI's main; no stored glass or
    star is made (--no-prepare, an empty cache)."""
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))
    failures = []
    read = 0
    for i, (name, doc, done) in enumerate(cases()):
        path = tmp_path / f"case{i}.toml"
        path.write_text(toml_text(doc))
        out = tmp_path / f"out{i}"
        rc = main(["run", str(path), "--out", str(out), "--quiet", "--no-prepare"])
        err = capsys.readouterr().err
        unreadable = []
        for snap in sorted(out.rglob("*.h5")) if out.exists() else []:
            try:
                with h5py.File(snap, "r") as f:
                    f.visititems(lambda _, obj: obj[()] if isinstance(obj, h5py.Dataset)
                                 else None)
            except Exception as exc:  # noqa: BLE001 (any failure to read is the finding)
                unreadable.append(f"{snap.name}: {exc}")
            read += 1
        # an error every rank meets, or one met on a rank alone (RankError)
        said = [line for line in err.splitlines() if ERROR_LINE.match(line)]
        if rc not in (0, 2, 3) or "Traceback" in err or unreadable or len(said) != (rc != 0):
            failures.append(f"{name} with {'; '.join(done)}: exit {rc}, {unreadable}\n{err}")
    assert not failures, "\n".join(failures)
    assert read > 16  # the completed runs wrote snapshots, and they were read
