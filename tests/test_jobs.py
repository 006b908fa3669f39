"""The Slurm job script's body, run under plain bash with SLURM_* variables:
one simulated preemption (the warning signal), a checkpoint, a restart, and
the same final bits as an uninterrupted run."""
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import ROOT

SETS = ["--set", "initial.n=14", "--set", "run.max_steps=60", "--set", "run.log_every=1",
        "--set", "run.output_every=0"]


@pytest.mark.slow
def test_slurm_script_survives_preemption(tmp_path):
    if not (shutil.which("mpirun.openmpi") or shutil.which("mpirun")):
        pytest.skip("no mpirun")
    parsph = Path(sys.executable).with_name("parsph")
    ref = subprocess.run([str(parsph), "run", "sedov", "--out", str(tmp_path / "ref"), "--quiet"]
                         + SETS, capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    env = dict(os.environ, SLURM_JOB_ID="4242", SLURM_NTASKS="2", SLURM_SUBMIT_DIR=str(ROOT),
               SCENE="sedov", OUT=str(tmp_path / "job"), EXTRA=" ".join(SETS),
               PARSPH=str(parsph), NUMBA_CACHE_DIR="", PATH=os.environ["PATH"])
    env.pop("NUMBA_CACHE_DIR")  # the script picks a per-job cache
    job = subprocess.Popen(["bash", str(ROOT / "jobs" / "slurm.sh")], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
    log = []
    try:
        for line in job.stdout:
            log.append(line)
            if line.startswith("step") and int(line.split()[1]) >= 10:
                job.send_signal(signal.SIGUSR1)  # what --signal=B:USR1@300 sends
                break
        rest, _ = job.communicate(timeout=300)
        log.append(rest)
    finally:
        if job.poll() is None:
            job.kill()
    text = "".join(log)
    assert job.returncode == 0, text
    assert "warning signal" in text and "restarting from" in text, text
    assert "has reached its end" in text or "done:" in text
    status = (tmp_path / "job" / "run_status.json").read_text()
    assert '"stopped": "end"' in status
    with h5py.File(tmp_path / "ref" / "snap_0001.h5") as a, \
            h5py.File(tmp_path / "job" / "snap_0001.h5") as b:
        for ds in ("Coordinates", "Velocities", "InternalEnergy", "SmoothingLength"):
            assert np.array_equal(a["PartType0"][ds][...], b["PartType0"][ds][...]), ds
    assert list((tmp_path / "job").glob("checkpoint_*.h5"))
