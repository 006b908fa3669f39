"""The run folder across runs: --overwrite replaces an earlier run whole, a restart
continues the logs from its checkpoint's step, Ctrl-C is said, and output paths
that cannot be written are refused in one line before the work."""
import csv
import subprocess
import sys

import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.errors import ParsphError, RunError, SceneError
from parsph.io.run_folder import check_fresh, clear_run, trim_logs
from parsph.scene import load_scene

PARSPH = [sys.executable, "-m", "parsph"]
SOD = ["initial.n_left=32", "run.output_every=0", "run.output_every_steps=1"]


def sod(out, sets, **kw):
    return Simulation(load_scene("sod", SOD + sets), comm=MPI.COMM_SELF, out_dir=out,
                      quiet=True, **kw)


def steps_of(path):
    with open(path, newline="") as f:
        return [int(float(r[0])) for r in list(csv.reader(f))[1:]]


def test_overwrite_leaves_nothing_of_the_earlier_run(tmp_path):
    sod(tmp_path, ["run.max_steps=5", "checkpoint.every_steps=2"]).run()
    (tmp_path / "notes.txt").write_text("mine")
    assert len(list(tmp_path.glob("snap_*.h5"))) == 6
    sod(tmp_path, ["run.max_steps=2"], overwrite=True).run()
    assert sorted(p.name for p in tmp_path.glob("snap_*.h5")) == \
        ["snap_0000.h5", "snap_0001.h5", "snap_0002.h5"]
    assert not list(tmp_path.glob("checkpoint_*.h5"))
    assert steps_of(tmp_path / "diagnostics.csv") == [0, 1, 2]
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_restart_cuts_the_logs_back_to_its_checkpoint(tmp_path):
    """A run that logged steps past its last checkpoint (stopped by Ctrl-C, killed)
    and is restarted from it logs each step once."""
    sod(tmp_path, ["run.max_steps=7", "checkpoint.every_steps=4"]).run()
    resumed = Simulation.from_checkpoint(tmp_path / "checkpoint_00000004.h5",
                                         comm=MPI.COMM_SELF, quiet=True,
                                         sets=["run.max_steps=9"])
    resumed.run()
    assert steps_of(tmp_path / "diagnostics.csv") == list(range(10))
    assert steps_of(tmp_path / "timing.csv") == list(range(1, 10))


def test_trim_logs_drops_later_and_torn_rows(tmp_path):
    log = tmp_path / "timing.csv"
    log.write_text("step,t\n1,0.1\n2,0.2\n3,0.3\n4,0.4\n5")  # a killed run's torn last line
    trim_logs(tmp_path, 3)
    assert log.read_text().split() == ["step,t", "1,0.1", "2,0.2", "3,0.3"]
    before = log.stat().st_mtime_ns
    trim_logs(tmp_path, 3)  # nothing to cut: the file is left as it is
    assert log.stat().st_mtime_ns == before


def test_a_checkpoint_finds_its_steps_in_the_logs(tmp_path, monkeypatch):
    """The logs are flushed at every checkpoint: a run killed after it (SIGKILL, no
    clean-up) has logged every step the checkpoint covers."""
    import parsph.io.output as output

    seen = {}
    real = output.write_checkpoint

    def spy(path, run):
        seen[run.step_count] = steps_of(path.parent / "timing.csv")
        real(path, run)

    monkeypatch.setattr(output, "write_checkpoint", spy)
    sod(tmp_path, ["run.max_steps=6", "checkpoint.every_steps=3"]).run()
    assert seen == {3: [1, 2, 3], 6: [1, 2, 3, 4, 5, 6]}


def test_ctrl_c_is_said_and_recorded(tmp_path, monkeypatch, capsys):
    import json

    from parsph import cli
    from parsph.engine import loop

    real = loop.Simulation.step

    def step(self):
        if self.step_count == 3:
            raise KeyboardInterrupt
        return real(self)

    monkeypatch.setattr(loop.Simulation, "step", step)
    code = cli.main(["run", "sod", "--out", str(tmp_path), "--quiet", "--set", "run.t_end=1"])
    err = capsys.readouterr().err
    assert code == 130 and "interrupted" in err and "Traceback" not in err
    status = json.loads((tmp_path / "run_status.json").read_text())
    assert status["stopped"] == "interrupted" and status["step"] == 3


def test_clear_run_and_check_fresh(tmp_path):
    for name in ("snap_0009.h5", "checkpoint_00000001.h5", "diagnostic_dt_collapse_step1.h5",
                 "diagnostics.csv", "timing.csv", "run_status.json", "mine.h5"):
        (tmp_path / name).write_text("x")
    with pytest.raises(RunError, match="already holds a run"):
        check_fresh(tmp_path)
    clear_run(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["mine.h5"]
    check_fresh(tmp_path)
    with pytest.raises(RunError, match="cannot use the output folder"):
        check_fresh(tmp_path / ("y" * 300))


@pytest.mark.parametrize("args", [
    ["reference", "--out", "{bad}/r.md"],
    ["bench", "hydro_box", "--steps", "1", "--n", "6", "--json", "{bad}/y.json"],
    ["bench", "hydro_box", "--steps", "1", "--n", "6", "--json", "{file}/y.json"],
    ["run", "sod", "--quiet", "--set", "run.max_steps=1", "--out", "{long}"],
])
def test_unwritable_outputs_are_one_line_before_the_work(tmp_path, args):
    (tmp_path / "afile").write_text("x")
    fill = {"bad": "/proc/no_such", "file": str(tmp_path / "afile"),
            "long": str(tmp_path / ("y" * 300))}
    p = subprocess.run(PARSPH + [a.format(**fill) for a in args], capture_output=True,
                       text=True, timeout=300, cwd=tmp_path)
    assert p.returncode != 0 and "Traceback" not in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "bench hydro_box" not in p.stdout  # refused before the benchmark ran


def test_sizes_need_two_particle_numbers():
    from parsph.bench.sizes import size_bench

    for sizes in ([10000], [27, 30]):  # 30 and 27 particles are both a lattice of 3^3
        with pytest.raises(ParsphError, match="at least two different"):
            size_bench("hydro_box", sizes, 1, None, MPI.COMM_SELF)


def test_arguments_that_would_do_nothing_are_said(tmp_path):
    """A restart with no step left, an empty --out, --t-end without --block: one line
    and a non-zero exit instead of a run that does nothing or goes elsewhere."""
    sod(tmp_path, ["run.max_steps=4", "checkpoint.every_steps=4"]).run()
    cases = [(["run", "--restart", str(tmp_path / "checkpoint_00000004.h5")], "no step to run"),
             (["run", "sod", "--out", ""], "needs a path"),
             (["bench", "hydro_box", "--t-end", "1"], "--t-end goes with --block")]
    for args, word in cases:
        p = subprocess.run(PARSPH + args, capture_output=True, text=True, timeout=120,
                           cwd=tmp_path)
        assert p.returncode != 0 and word in p.stderr, p.stderr
        assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_a_restart_keeps_its_particles_and_its_own_folder(tmp_path):
    """--set may not change what the checkpoint fixed ([initial], [domain], [units]: it
    would be ignored, or change what the numbers mean), and --out may not be another
    run's folder (the two would mix)."""
    sod(tmp_path / "a", ["run.max_steps=4", "checkpoint.every_steps=4"]).run()
    sod(tmp_path / "b", ["run.max_steps=1"]).run()
    ckpt = tmp_path / "a" / "checkpoint_00000004.h5"
    for sets in (["initial.n_left=64"], ["domain=off"], ["units.mass=msun"]):
        with pytest.raises(SceneError, match="cannot change at a restart"):
            Simulation.from_checkpoint(ckpt, comm=MPI.COMM_SELF, quiet=True, sets=sets)
    with pytest.raises(RunError, match="already holds another run"):
        Simulation.from_checkpoint(ckpt, comm=MPI.COMM_SELF, quiet=True,
                                   out_dir=tmp_path / "b")
    again = Simulation.from_checkpoint(ckpt, comm=MPI.COMM_SELF, quiet=True,
                                       out_dir=tmp_path / "a", sets=["run.max_steps=5"])
    assert again.run().steps == 5
