"""``parsph study`` end to end on the smallest sizes: the files it writes, the
numbers in them, and one clear line for a bad name. No speed is asserted."""
import csv
import math
import subprocess
import sys

import pytest

from conftest import ROOT

PARSPH = [sys.executable, "-m", "parsph"]


@pytest.fixture(scope="module")
def forces_study(tmp_path_factory):
    """Tree forces on 2,000 Plummer particles at theta 0.8 and 0.3."""
    from parsph.study import VALUES

    out = tmp_path_factory.mktemp("study")
    saved = VALUES["theta"]["quick"]
    VALUES["theta"]["quick"] = (0.8, 0.3)
    try:
        from mpi4py import MPI

        from parsph.study import run_study

        rows = run_study("forces", "theta", "quick", "forces=2000", 1, str(out), MPI.COMM_SELF)
    finally:
        VALUES["theta"]["quick"] = saved
    return out, rows


def test_study_writes_table_markdown_and_plot(forces_study):
    out, _ = forces_study
    with open(out / "study.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["knob"], r["value"], r["metric"]) for r in rows] == \
        [("theta", "0.8", "rms_force"), ("theta", "0.3", "rms_force")]
    for r in rows:
        for col in ("error", "us_per_update", "wall_s"):
            assert math.isfinite(float(r[col])) and float(r[col]) > 0, (col, r)
        assert int(r["particles"]) == 2000 and r["failed"] == ""
    # a smaller opening angle opens more nodes: the force error must fall
    assert float(rows[1]["error"]) < 0.5 * float(rows[0]["error"]), rows
    md = (out / "study.md").read_text()
    assert "parsph study --problems forces --knobs theta --quick --n forces=2000" in md
    assert "| theta | 0.3 | 2,000 |" in md and "study_forces_rms_force.png" in md
    png = (out / "study_forces_rms_force.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


def test_sod_case_measures_l1_and_cost(tmp_path):
    """A 64|8-particle tube: L1 errors and costs come out finite; the
    exact-h default is within the Sod test's bound."""
    from mpi4py import MPI

    from parsph.study import Case, run_case

    case = Case("sod", "courant", "0.3", ("initial.n_left=64", "run.snapshots=false",
                                          "integrator.courant=0.3"))
    r = run_case(case, MPI.COMM_SELF)
    assert r["particles"] == 72 and r["steps"] > 10
    assert 0 < r["L1_rho"] < 0.05 and 0 < r["L1_v"] < 0.1, r
    assert r["s_per_update"] > 0 and r["s_per_particle"] > r["s_per_update"]


def test_cooling_case_measures_the_rate_law():
    """The radiation knob's case on the cooling sphere: the second-order update at 100
    steps within 1e-4 of the rate law (measured 6.0e-5), E_tot + E_rad to rounding;
    the knob's step count is that of the scene's own end time."""
    from mpi4py import MPI

    from parsph.scene import load_scene
    from parsph.study import run_case
    from parsph.study.plan import plan
    from parsph.study.tables import T_COOLING

    assert load_scene("cooling_sphere").run.t_end == T_COOLING
    cases = plan(["cooling"], ["radiation"], "quick", {"cooling": 300})
    assert [c.value for c in cases] == ["stamatellos, 100 steps", "rosenbrock, 100 steps",
                                        "stamatellos, 10 steps"]
    r = run_case(cases[1], MPI.COMM_SELF)
    assert r["particles"] == 300 and r["steps"] == 100
    assert 1e-6 < r["u_rate_law"] < 1e-4 and r["energy_rad"] < 1e-12, r


@pytest.mark.parametrize("args, word", [
    (["--knobs", "theta,opening"], "unknown knob 'opening': allowed theta, criterion"),
    (["--problems", "noh"], "unknown problem 'noh': allowed sod, sedov, forces"),
    (["--n", "sod=two"], "--n 'sod=two'"),
    (["--problems", ""], "no problem named in ''"),  # not "every problem"
])
def test_bad_names_exit_2_with_one_line(tmp_path, args, word):
    p = subprocess.run(PARSPH + ["study", "--quick", "--out", str(tmp_path)] + args,
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 2, p.stderr
    assert word in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not (tmp_path / "study.csv").exists()


def test_knob_that_acts_on_no_selected_problem_is_refused():
    from parsph.errors import SceneError
    from parsph.study import SIZES, plan

    with pytest.raises(SceneError, match="no selected knob acts"):
        plan(["sod"], ["theta"], "quick", SIZES["quick"])


def test_a_stop_signal_ends_the_study_and_keeps_the_finished_cases(tmp_path, monkeypatch):
    """SIGTERM (a job's time limit, `timeout`) stops a case's run at a checkpoint: the
    study must not take that cut run as a result and go on, but stop, non-zero, with
    the cases finished before it written."""
    from mpi4py import MPI

    from parsph.engine import RunResult
    from parsph.errors import Stopped
    from parsph.study import case as case_mod
    from parsph.study import run as run_mod

    class Cut:  # a case's run that a stop signal ended after three steps
        def run(self):
            return RunResult(3, 0.1, 1.0, 1.0, [0.01] * 3, "signal")

    monkeypatch.setattr(case_mod, "_simulation", lambda *a, **k: Cut())
    with pytest.raises(Stopped, match="stopped after 0 of 3 cases .none finished"):
        run_mod.run_study("sod", "courant", "quick", None, 1, str(tmp_path), MPI.COMM_SELF)
    assert not (tmp_path / "study.csv").exists()
    done = []

    def first_then_cut(case, comm, ranks):  # the second case is the one cut
        done.append(case)
        return {"failed": "unstable"} if len(done) == 1 else case_mod.case_or_failure(case, comm)

    monkeypatch.setattr(run_mod, "case_result", first_then_cut)
    with pytest.raises(Stopped, match="stopped after 1 of 3 cases"):
        run_mod.run_study("sod", "courant", "quick", None, 1, str(tmp_path), MPI.COMM_SELF)
    assert len((tmp_path / "study.csv").read_text().strip().splitlines()) > 1
    assert Stopped.exit_code == 143
