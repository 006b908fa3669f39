"""The job scripts without a batch system: jobs/local.sh through one preemption,
jobs/slurm.sh against stand-in Slurm commands (what it launches and submits),
and parsph.jobs, which reads a job's resources back for the next job.
tests/test_slurm.py runs the same scripts on a real Slurm."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import ROOT
from parsph.jobs import parse_scontrol, signal_lead, slurm_next

PARSPH = Path(sys.executable).with_name("parsph")
SETS = ["--set", "initial.n=14", "--set", "run.max_steps=60", "--set", "run.log_every=1",
        "--set", "run.output_every=0"]


def _needs_mpirun():
    if not (shutil.which("mpirun.openmpi") or shutil.which("mpirun")):
        pytest.skip("no mpirun")


def _reference(tmp_path: Path, sets=SETS) -> Path:
    ref = subprocess.run([str(PARSPH), "run", "sedov", "--out", str(tmp_path / "ref"), "--quiet"]
                         + sets, capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    return tmp_path / "ref"


def _same_snapshot(a_dir: Path, b_dir: Path) -> None:
    with h5py.File(a_dir / "snap_0001.h5") as a, h5py.File(b_dir / "snap_0001.h5") as b:
        for ds in a["PartType0"]:
            assert np.array_equal(a["PartType0"][ds][...], b["PartType0"][ds][...]), ds


def _signal_at_step(job: subprocess.Popen, step: int, sig=signal.SIGUSR1) -> str:
    log = []
    try:
        for line in job.stdout:
            log.append(line)
            if line.startswith("step") and int(line.split()[1]) >= step:
                job.send_signal(sig)
                break
        rest, _ = job.communicate(timeout=300)
        log.append(rest)
    finally:
        if job.poll() is None:
            job.kill()
    return "".join(log)


@pytest.mark.slow
def test_local_script_survives_preemption(tmp_path, checkout_numba_cache):
    """jobs/local.sh under plain bash, even where Slurm is installed: stopped by a
    signal, run again, the same final bits as an uninterrupted run."""
    _needs_mpirun()
    ref = _reference(tmp_path)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "NUMBA_CACHE"))}
    env.update(SCENE="sedov", OUT=str(tmp_path / "job"), EXTRA=" ".join(SETS), NP="2",
               PARSPH=str(PARSPH), NUMBA_CACHE_DIR=str(checkout_numba_cache))
    job = subprocess.Popen(["bash", str(ROOT / "jobs" / "local.sh")], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
    first = _signal_at_step(job, 10)
    assert job.returncode == 0, first
    assert "warning signal (USR1) during the run" in first, first
    assert "run the job again" in first
    # the start-up line counts every rank's particles (14^3), not rank 0's
    assert "'sedov', 2744 particles, 2 rank(s)" in first, first
    again = subprocess.run(["bash", str(ROOT / "jobs" / "local.sh")], capture_output=True,
                           text=True, env=env, cwd=tmp_path, timeout=300)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "restarting from" in again.stdout and "has reached its end" in again.stdout
    assert '"stopped": "end"' in (tmp_path / "job" / "run_status.json").read_text()
    _same_snapshot(ref, tmp_path / "job")
    assert checkout_numba_cache.exists(), "a cache the user gave is kept"


# ---- jobs/slurm.sh against stand-in Slurm commands ------------------------------------

def _stand_in_slurm(tmp_path: Path, record: dict) -> dict:
    """A bin folder with scontrol, srun and sbatch that write what they were given."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    calls = tmp_path / "calls"
    calls.mkdir()
    fields = " ".join(f"{k}={v}" for k, v in record.items())
    (bin_dir / "scontrol").write_text(f"#!/bin/bash\necho '{fields}'\n")
    # srun: record the options, then run the command once (rank independence: one
    # rank gives the same bits)
    (bin_dir / "srun").write_text(f"""#!/bin/bash
echo "$*" >> {calls}/srun
while [[ "$1" == -* ]]; do shift; done
exec "$@"
""")
    (bin_dir / "sbatch").write_text(f"""#!/bin/bash
printf '%s\\n' "$@" > {calls}/sbatch
env > {calls}/sbatch.env
echo "Submitted batch job 4243"
""")
    for f in bin_dir.iterdir():
        f.chmod(0o755)
    return {"PATH": f"{bin_dir}:{os.environ['PATH']}", "calls": calls}


def _record(tmp_path: Path, **over) -> dict:
    rec = {"JobId": "4242", "JobName": "parsph", "Account": "astro", "QOS": "normal",
           "TimeLimit": "02:00:00", "Partition": "short", "NumNodes": "1", "NumTasks": "2",
           "CPUs/Task": "1", "NtasksPerN:B:S:C": "0:0:*:*", "MinMemoryNode": "0",
           "Features": "(null)", "EndTime": "2099-01-01T00:00:00",
           "Command": str(ROOT / "jobs" / "slurm.sh"), "WorkDir": str(tmp_path / "sub dir"),
           "StdErr": str(tmp_path / "sub dir" / "parsph-4242.log"),
           "StdOut": str(tmp_path / "sub dir" / "parsph-4242.log")}
    rec.update(over)
    return rec


def _slurm_job_env(tmp_path: Path, stand_in: dict, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "NUMBA_CACHE"))}
    env.update(PATH=stand_in["PATH"], SLURM_JOB_ID="4242", SLURM_NTASKS="2",
               SLURM_JOB_NUM_NODES="1", SLURM_SUBMIT_DIR=str(tmp_path / "sub dir"),
               SCENE="sedov", OUT=str(tmp_path / "job"), EXTRA=" ".join(SETS),
               PARSPH=str(PARSPH), TMPDIR=str(tmp_path))
    env.update(extra)
    return env


def _spooled_copy(tmp_path: Path) -> Path:
    """Slurm runs a copy of the script from its spool folder, not jobs/slurm.sh."""
    spool = tmp_path / "spool" / "job04242"
    spool.mkdir(parents=True)
    shutil.copy(ROOT / "jobs" / "slurm.sh", spool / "slurm_script")
    (tmp_path / "sub dir").mkdir()
    return spool / "slurm_script"


@pytest.mark.slow
def test_slurm_script_launches_with_pmix_and_resubmits_what_it_holds(tmp_path,
                                                                    checkout_numba_cache):
    ref = _reference(tmp_path)
    stand_in = _stand_in_slurm(tmp_path, _record(tmp_path))
    script = _spooled_copy(tmp_path)
    env = _slurm_job_env(tmp_path, stand_in, NUMBA_CACHE_DIR=str(checkout_numba_cache))
    job = subprocess.Popen(["bash", str(script)], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path / "sub dir")
    first = _signal_at_step(job, 10)
    assert job.returncode == 0, first
    calls = stand_in["calls"]
    assert (calls / "srun").read_text().split()[0] == "--mpi=pmix"
    args = (calls / "sbatch").read_text().splitlines()
    for want in ("--ntasks=2", "--time=120:00", "--partition=short", "--account=astro",
                 "--qos=normal", f"--chdir={tmp_path / 'sub dir'}",
                 f"--output={tmp_path / 'sub dir' / 'parsph-%j.log'}", "--open-mode=append",
                 "--signal=B:USR1@300"):
        assert want in args, (want, args)
    assert args[-1] == str(ROOT / "jobs" / "slurm.sh")
    sub_env = (calls / "sbatch.env").read_text().splitlines()
    assert f"NUMBA_CACHE_DIR={checkout_numba_cache}" in sub_env, "the user's cache is passed on"
    assert not [v for v in sub_env if v.startswith("SLURM_") and not v.startswith("SLURM_CONF=")]
    # the next job, as sbatch would start it: continues from the checkpoint to the end
    env2 = dict(env, SLURM_JOB_ID="4243", PARSPH_SRUN_MPI="pmi2")
    again = subprocess.run(["bash", str(script)], capture_output=True, text=True, env=env2,
                           cwd=tmp_path / "sub dir", timeout=300)
    assert again.returncode == 0, again.stdout + again.stderr
    assert f"numba cache {checkout_numba_cache};" in again.stdout
    assert (calls / "srun").read_text().splitlines()[-1].split()[0] == "--mpi=pmi2"
    _same_snapshot(ref, tmp_path / "job")


def test_slurm_script_warned_during_warmup_submits_the_next_job(tmp_path):
    stand_in = _stand_in_slurm(tmp_path, _record(tmp_path))
    script = _spooled_copy(tmp_path)
    slow = tmp_path / "slow-parsph"   # a warm-up that takes its time, as a first compile does
    slow.write_text(f"#!/bin/bash\nif [ \"$1\" = warmup ]; then exec sleep 60; fi\n"
                    f"exec {PARSPH} \"$@\"\n")
    slow.chmod(0o755)
    (tmp_path / "python").write_text(f"#!/bin/bash\nexec {sys.executable} \"$@\"\n")
    (tmp_path / "python").chmod(0o755)
    env = _slurm_job_env(tmp_path, stand_in, PARSPH=str(slow))
    job = subprocess.Popen(["bash", str(script)], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path / "sub dir")
    t0 = time.monotonic()
    line = job.stdout.readline()
    assert "warming it" in line, line
    time.sleep(1)
    job.send_signal(signal.SIGUSR1)
    rest, _ = job.communicate(timeout=30)
    assert job.returncode == 0, line + rest
    assert time.monotonic() - t0 < 30, "the warm-up was stopped, not waited for"
    assert "warning signal (USR1) during the warm-up" in rest, rest
    assert f"numba cache {tmp_path / 'numba-parsph-4242'};" in line, "one cache per job"
    assert (stand_in["calls"] / "sbatch").exists(), rest
    assert not (stand_in["calls"] / "srun").exists(), "no run after the warning"
    sub_env = (stand_in["calls"] / "sbatch.env").read_text()
    assert "NUMBA_CACHE_DIR=" not in sub_env, "the next job makes its own cache"
    assert not (tmp_path / "numba-parsph-4242").exists(), "the job's own cache is removed"


def test_slurm_script_finds_its_folder_or_says_so(tmp_path):
    stand_in = _stand_in_slurm(tmp_path, _record(tmp_path, Command="(null)"))
    script = _spooled_copy(tmp_path)
    r = subprocess.run(["bash", str(script)], capture_output=True, text=True,
                       env=_slurm_job_env(tmp_path, stand_in), cwd=tmp_path / "sub dir",
                       timeout=60)
    assert r.returncode == 2 and "PARSPH_JOBS_DIR" in r.stderr, r.stderr


# ---- parsph.jobs -------------------------------------------------------------------------

def _fields(**over) -> dict:
    base = ("JobId=77 JobName=big run UserId=u(1) Account=(null) QOS=(null) "
            "TimeLimit=1-00:00:00 Partition=cpu NumNodes=2 NumCPUs=64 NumTasks=64 CPUs/Task=1 "
            "NtasksPerN:B:S:C=32:0:*:* TRES=cpu=64 MinCPUsNode=1 MinMemoryCPU=2G "
            "MinMemoryNode=0 Features=skylake Command=/home/a b/parsph/jobs/slurm.sh "
            "WorkDir=/home/a b/runs-77 StdErr=/home/a b/runs-77/log-77.txt StdIn=/dev/null "
            "StdOut=/home/a b/runs-77/log-77.txt EndTime=2026-12-17T12:00:00")
    f = parse_scontrol(base)
    f.update(over)
    return f


def test_scontrol_fields_with_spaces_in_paths():
    f = _fields()
    assert f["JobName"] == "big run" and f["Command"] == "/home/a b/parsph/jobs/slurm.sh"
    assert f["WorkDir"] == "/home/a b/runs-77" and f["CPUs/Task"] == "1"


def test_next_job_asks_for_the_same_resources():
    args = slurm_next(_fields(), "77", 300)
    for want in ("--job-name=big run", "--ntasks=64", "--nodes=2", "--ntasks-per-node=32",
                 "--partition=cpu", "--constraint=skylake", "--mem-per-cpu=2G", "--time=1440:00",
                 "--chdir=/home/a b/runs-77", "--output=/home/a b/runs-77/log-%j.txt",
                 "--signal=B:USR1@300", "--export=ALL,PARSPH_SIGNAL_LEAD=300"):
        assert want in args, (want, args)
    assert not any(a.startswith(("--account", "--qos", "--error")) for a in args), args
    assert args[-1] == "/home/a b/parsph/jobs/slurm.sh"


def test_signal_lead_is_kept_measured_or_capped():
    end = _fields()["EndTime"]
    from datetime import datetime

    t_end = datetime.fromisoformat(end).timestamp()
    f = _fields()
    assert signal_lead(f, None, 120.0) == 120                    # PARSPH_SIGNAL_LEAD
    assert signal_lead(f, t_end - 57.0, None) == 60               # measured, rounded up
    assert signal_lead(f, t_end - 20000.0, None) == 300           # by hand: the header's
    assert signal_lead(f, t_end - 900.0, None) == 900             # a longer lead, measured
    short = _fields(TimeLimit="00:01:00", Command=str(ROOT / "jobs" / "slurm.sh"))
    assert signal_lead(short, None, None) == 30                   # 300 > half of 1 minute


def test_job_logs_are_not_tracked():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    r = subprocess.run(["git", "check-ignore", "-q", "parsph-1234.log"], cwd=ROOT)
    assert r.returncode == 0, "parsph-<job>.log must be ignored by git"
