"""Snapshots, initial conditions from files, checkpoints, restarts and run safety."""
import os
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.io.diagnostics import conserved
from parsph.errors import RunError, SceneError
from parsph.io.checkpoint import read_checkpoint
from parsph.parallel import launch
from parsph.scene import load_scene

PARSPH = [sys.executable, "-m", "parsph"]
#: the command line with a fault patched in (see tests/faults.py)
FAULTS = [sys.executable, os.path.join(os.path.dirname(__file__), "faults.py")]


def sim_of(name, sets, out):
    return Simulation(load_scene(name, sets), comm=MPI.COMM_SELF, out_dir=out, quiet=True)


def fields_equal(a, b, names=("pos", "vel", "u", "h", "rho", "acc")):
    for n in names:
        if n in a.store:
            assert np.array_equal(a.store[n], b.store[n]), n


# ---- initial conditions from HDF5 ------------------------------------------

def file_ics(path, tmp_path, sets=()):
    return sim_of("sod", ["initial=off", "initial.kind=file", f"initial.file={path}"] + list(sets),
                  tmp_path / "from_file")


def test_snapshot_is_valid_initial_conditions(tmp_path):
    first = sim_of("sod", ["run.t_end=0.005"], tmp_path / "a")
    first.run()
    again = file_ics(tmp_path / "a" / "snap_0001.h5", tmp_path)
    order = np.argsort(again.store["id"])
    ref = np.argsort(first.store["id"])
    assert np.array_equal(again.store["pos"][order], first.store["pos"][ref])
    assert np.array_equal(again.store["u"][order], first.store["u"][ref])


@pytest.mark.parametrize("damage,expect", [
    (lambda g: g.__delitem__("Velocities"), "missing dataset /PartType0/Velocities"),
    (lambda g: g["Coordinates"].__setitem__((7, 1), np.nan), "Coordinates has non-finite values; the first at index 7"),
    (lambda g: g["Masses"].__setitem__(3, -1.0), "Masses must be > 0; index 3"),
    (lambda g: g["ParticleIDs"].__setitem__(5, 2), "ParticleIDs has duplicates; the first is ID 2 at index 2"),
    (lambda g: g["SmoothingLength"].__setitem__(0, 0.0), "SmoothingLength must be > 0; index 0"),
])
def test_bad_initial_conditions_are_named(tmp_path, damage, expect):
    sim_of("sod", ["run.t_end=0.001"], tmp_path / "a").run()
    path = tmp_path / "a" / "snap_0000.h5"
    with h5py.File(path, "r+") as f:
        g = f["PartType0"]
        ids = g["ParticleIDs"][...]
        order = np.argsort(ids)
        for k in list(g):  # put the file in ID order so indices are predictable
            data = g[k][...][order]
            del g[k]
            g[k] = data
        damage(g)
    with pytest.raises(SceneError) as exc:
        file_ics(path, tmp_path)
    assert expect in str(exc.value), str(exc.value)


# ---- readers elsewhere ---------------------------------------------------

@pytest.fixture(scope="module")
def sedov_snapshot(tmp_path_factory):
    out = tmp_path_factory.mktemp("sedov")
    sim = sim_of("sedov", ["initial.n=12", "run.max_steps=2"], out)
    sim.run()
    return out / "snap_0001.h5", sim.store.n, float(sim.store["mass"].sum())


def test_yt_opens_snapshot(sedov_snapshot):
    """yt reads the file as GADGET-HDF5; its units come from unit_base (yt does not
    read /Units of GADGET files), which parsph.io.snapshot.yt_unit_base supplies."""
    from parsph.io.snapshot import yt_unit_base

    yt = pytest.importorskip("yt")
    path, n, mass = sedov_snapshot
    ad = yt.load(str(path)).all_data()
    assert ad["PartType0", "particle_mass"].size == n
    assert float(ad["PartType0", "particle_mass"].to("code_mass").sum()) == pytest.approx(mass, rel=1e-12)
    ad = yt.load(str(path), unit_base=yt_unit_base(path)).all_data()
    assert float(ad["PartType0", "particle_mass"].in_cgs().sum()) == pytest.approx(mass, rel=1e-12)
    assert float(ad["PartType0", "particle_position"].in_cgs().max()) <= 0.5


def test_pynbody_opens_snapshot(sedov_snapshot):
    pynbody = pytest.importorskip("pynbody")
    path, n, mass = sedov_snapshot
    f = pynbody.load(str(path))
    assert len(f.gas) == n
    assert float(f.gas["mass"].in_units("g").sum()) == pytest.approx(mass, rel=1e-12)


# ---- checkpoints and restarts --------------------------------------------

@pytest.mark.parametrize("name,sets", [
    ("sod", []),
    ("sphere", ["integrator.kind=heun", "viscosity.balsara=true"]),
    ("evrard", ["initial.n=800", "gravity.criterion=relative"]),
    ("box", ["initial.n=8", "hydro.n_neigh=30", "hydro.h_method=iterative", "run.t_end=10"]),
    # block time steps: a step is a cycle; the neighbour-step limiter wakes particles
    ("sedov", ["initial.n=12", "integrator.block_levels=4", "run.t_end=1"]),
    ("evrard", ["initial.n=800", "integrator.block_levels=3"]),
    # grad-h: the solver starts from the checkpoint's h
    ("evrard", ["initial.n=800", "hydro.formulation=gradh"]),
    ("sedov", ["initial.n=12", "integrator.block_levels=4", "run.t_end=1",
               "hydro.formulation=gradh"]),
    ("plummer", ["initial.n=800", "gravity.h_grav=gradh"]),
])
def test_restart_is_bitwise(tmp_path, name, sets):
    """40 steps straight = 20 steps, checkpoint, restart, 20 more."""
    common = sets + ["run.max_steps=40", "checkpoint.every_steps=20"]
    straight = sim_of(name, common, tmp_path / "straight")
    straight.run()
    resumed = Simulation.from_checkpoint(tmp_path / "straight" / "checkpoint_00000020.h5",
                                         comm=MPI.COMM_SELF, out_dir=tmp_path / "resumed",
                                         quiet=True)
    assert resumed.step_count == 20
    resumed.run()
    assert resumed.step_count == 40 and resumed.dt_history == straight.dt_history
    fields_equal(straight, resumed)
    a = np.genfromtxt(tmp_path / "straight" / "diagnostics.csv", delimiter=",", names=True)
    b = np.genfromtxt(tmp_path / "resumed" / "diagnostics.csv", delimiter=",", names=True)
    assert a.size == 41
    for col in ("E_tot", "E_tot_int"):  # the integrated Omega carries over too
        if col in a.dtype.names:
            assert b[col][-1] == pytest.approx(a[col][-1], rel=1e-12, abs=1e-15)


def test_restart_switches_to_block_steps(tmp_path):
    """A global-step checkpoint continues with block steps (--set at the restart):
    the block-step state is started, and the energy stays where global steps keep it."""
    sim_of("evrard", ["initial.n=800", "run.max_steps=10", "checkpoint.every_steps=10"],
           tmp_path / "global").run()
    ckpt = tmp_path / "global" / "checkpoint_00000010.h5"
    resumed = Simulation.from_checkpoint(ckpt, comm=MPI.COMM_SELF, out_dir=tmp_path / "block",
                                         sets=["integrator.block_levels=3", "run.max_steps=13"],
                                         quiet=True)
    e0 = conserved(resumed.view)
    resumed.run()
    assert resumed.step_count == 13 and resumed.integrator.name == "leapfrog.block"
    e1 = conserved(resumed.view)
    assert abs(e1["E_tot_int"] - e0["E_tot_int"]) < 1e-4 * abs(e0["E_tot_int"])


def test_checkpoints_kept_and_complete(tmp_path):
    sim_of("sod", ["run.max_steps=25", "checkpoint.every_steps=5", "checkpoint.keep=2"],
           tmp_path).run()
    names = sorted(p.name for p in tmp_path.glob("checkpoint_*.h5"))
    assert names == ["checkpoint_00000020.h5", "checkpoint_00000025.h5"]
    source, state, fields = read_checkpoint(tmp_path / names[-1])
    assert state["step_count"] == 25 and fields["pos"].shape == (576, 3)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    with pytest.raises(RunError, match="not a checkpoint"):
        read_checkpoint(tmp_path / "snap_0000.h5")


def test_sigterm_writes_checkpoint_and_restart_matches(tmp_path):
    """SIGTERM mid-run: a checkpoint, exit 0; the restart ends on the same bits."""
    args = ["run", "sedov", "--set", "initial.n=14", "--set", "run.max_steps=60",
            "--set", "run.log_every=1", "--set", "run.output_every=0"]
    ref = subprocess.run(PARSPH + args + ["--out", str(tmp_path / "ref"), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    p = subprocess.Popen(PARSPH + args + ["--out", str(tmp_path / "cut")], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    for line in p.stdout:
        if line.startswith("step") and int(line.split()[1]) >= 10:
            p.send_signal(signal.SIGTERM)
            break
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert "signal received: checkpoint" in out
    ckpt = sorted((tmp_path / "cut").glob("checkpoint_*.h5"))
    assert len(ckpt) == 1
    again = subprocess.run(PARSPH + ["run", "--restart", str(ckpt[0]), "--quiet"],
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    with h5py.File(tmp_path / "ref" / "snap_0001.h5") as a, \
            h5py.File(tmp_path / "cut" / "snap_0001.h5") as b:
        for ds in ("Coordinates", "Velocities", "InternalEnergy", "SmoothingLength"):
            assert np.array_equal(a["PartType0"][ds][...], b["PartType0"][ds][...]), ds


# ---- run safety ---------------------------------------------------------------

def test_non_finite_value_stops_with_diagnosis(tmp_path):
    sim = sim_of("sod", ["run.t_end=0.01"], tmp_path)
    sim.initialise()
    victim = int(sim.store["id"][100])
    sim.store["u"][100] = np.nan
    with pytest.raises(RunError) as exc:
        sim.advance()
    msg = str(exc.value)
    assert "non-finite values in field" in msg and "after step 1" in msg and "particle ID" in msg
    snap = tmp_path / "diagnostic_non_finite_step00000001.h5"
    assert str(snap) in msg and snap.exists()
    with h5py.File(snap) as f:
        ids = f["PartType0/ParticleIDs"][...]
        assert not np.isfinite(f["PartType0/InternalEnergy"][...][ids == victim]).any()


def test_first_non_finite_finds_each_kind_and_not_a_sum_that_overflows():
    from parsph.engine.health import first_non_finite
    from parsph.particles import ParticleStore

    n = 50
    rng = np.random.default_rng(2)
    fields = {k: rng.normal(size=(n, 3)) for k in ("pos", "vel", "acc")}
    fields |= {k: rng.uniform(1, 2, n) for k in ("h", "rho", "u", "P", "cs")}
    fields |= {"id": np.arange(n) + 7}
    store = ParticleStore.from_arrays(fields)
    own = slice(0, n)
    assert first_non_finite(store, own) is None
    store["pos"][:] = 1e308  # finite, but their sum overflows: still no finding
    store["rho"][:] = -1e308
    with np.errstate(all="raise"):  # and no floating-point warning on the way
        assert first_non_finite(store, own) is None
    # the sound speed alone can go (a box of 1e-308 across: every other field finite)
    for name, row, bad in (("acc", 11, np.inf), ("vel", 3, -np.inf), ("u", 40, np.nan),
                           ("cs", 5, np.nan), ("P", 0, np.inf)):
        store[name][row] = bad
        found = first_non_finite(store, own)
        store[name][row] = 1.0
        assert found[:3] == (name, 1, row + 7)


def test_time_step_floor_stops_with_diagnosis(tmp_path):
    p = subprocess.run(PARSPH + ["run", "sod", "--out", str(tmp_path), "--quiet",
                                 "--set", "integrator.dt_min=1.0"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 3
    assert "time step collapsed" in p.stderr and "diagnostic snapshot" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert (tmp_path / "diagnostic_dt_collapse_step00000000.h5").exists()


def test_unwritable_output_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    p = subprocess.run(PARSPH + ["run", "sod", "--out", str(blocker / "run"), "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 3 and "cannot create the output folder" in p.stderr
    assert "Traceback" not in p.stderr


def test_sigkill_of_one_rank_mid_write(tmp_path):
    """Kill -9 one of two ranks while a snapshot is half written: the job ends
    within 30 s with a non-zero status, and every file under a final name is
    complete."""
    import time

    if launch.mpirun() is None:
        pytest.skip("no mpirun")
    job = launch.start_ranks(2, FAULTS + ["--write-delay", "2", "--", "run", "sedov", "--set",
                                          "initial.n=16", "--set", "run.max_steps=50", "--set",
                                          "run.output_every_steps=1", "--out", str(tmp_path),
                                          "--quiet"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 120
        while not (tmp_path / ".snap_0001.h5.tmp").exists():
            assert time.time() < deadline and job.poll() is None, "the run never wrote snapshot 1"
            time.sleep(0.05)
        ranks = subprocess.run(["pgrep", "-P", str(job.pid)], capture_output=True,
                               text=True).stdout.split()
        assert len(ranks) == 2, ranks
        killed = time.time()
        os.kill(int(ranks[1]), signal.SIGKILL)
        job.communicate(timeout=30)
        assert time.time() - killed < 30
        assert job.returncode != 0
    finally:
        if job.poll() is None:
            job.kill()
    finals = sorted(tmp_path.glob("snap_*.h5"))
    assert [p.name for p in finals] == ["snap_0000.h5"]
    for p in finals:
        with h5py.File(p) as f:
            n = f["Header"].attrs["NumPart_Total"][0]
            assert all(f["PartType0"][k].shape[0] == n for k in f["PartType0"])
            assert np.all(np.isfinite(f["PartType0/Coordinates"][...]))


def test_exception_on_one_rank_ends_the_job(tmp_path):
    """An exception on rank 1 only: the job ends within seconds, non-zero, with
    that rank's message (no rank left waiting in a collective)."""
    import time

    if launch.mpirun() is None:
        pytest.skip("no mpirun")
    t0 = time.time()
    p = launch.run_ranks(2, FAULTS + ["--raise", "1:5", "--", "run", "sod", "--out",
                                      str(tmp_path), "--quiet"], timeout=120)
    assert p.returncode != 0
    assert "injected fault on rank 1 at step 5" in p.stderr
    assert time.time() - t0 < 60


def test_gathered_write_without_parallel_hdf5(tmp_path, monkeypatch):
    """Where h5py lacks MPI the owned slices are gathered and rank 0 writes alone:
    the same file."""
    import parsph.io.snapshot as snapshot

    sim = sim_of("sod", ["run.t_end=0.002"], tmp_path / "a")
    sim.run()
    monkeypatch.setattr(snapshot, "PARALLEL_HDF5", False)
    snapshot.write_snapshot(tmp_path / "gathered.h5", sim.view)
    with h5py.File(tmp_path / "gathered.h5") as g, h5py.File(tmp_path / "a" / "snap_0001.h5") as f:
        for k in f["PartType0"]:
            assert np.array_equal(f["PartType0"][k][...], g["PartType0"][k][...]), k


def test_unwritable_output_on_two_ranks_stops_both(tmp_path):
    """Only rank 0 creates the folder; its failure must stop rank 1 too (no hang)."""
    if launch.mpirun() is None:
        pytest.skip("no mpirun")
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    p = launch.run_ranks(2, PARSPH + ["run", "sod", "--out", str(blocker / "run"), "--quiet"],
                         timeout=120)
    assert p.returncode == 3 and p.stderr.count("cannot create the output folder") == 1


def test_stop_signal_while_the_final_snapshot_is_written(tmp_path):
    """A SIGTERM that arrives after the last step, while the run closes its output,
    is noted in the log; the run ends normally with its final snapshot."""
    sim = Simulation(load_scene("sod", ["run.max_steps=3"]), comm=MPI.COMM_SELF,
                     out_dir=tmp_path, quiet=True)
    close = sim.output.close

    def close_after_a_signal(**kw):
        os.kill(os.getpid(), signal.SIGTERM)
        return close(**kw)

    sim.output.close = close_after_a_signal
    result = sim.run()
    assert result.stopped == "end" and result.steps == 3
    assert sorted(tmp_path.glob("snap_*.h5"))
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
