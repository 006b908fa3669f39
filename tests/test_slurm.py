"""jobs/slurm.sh on a real Slurm: a private single-node cluster (tests/slurm_cluster.py)
takes the jobs exactly as jobs/README.md says to submit them, and every chain must
end with run_status "end" and the same final bits as an uninterrupted run.

The scenarios run side by side on the one node:
  ends       a run from start to end, submitted from a folder outside the checkout
  scancel    a chain stopped by `scancel --signal=USR1 --batch`, submitted from the
             checkout root with --account and --output on the sbatch line
  timelimit  a chain cut by a real two-minute --time limit with --signal=B:USR1@30
  warmup     a warning during the numba warm-up of a job with its own, fresh cache
"""
from __future__ import annotations

import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import ROOT
from parsph.parallel import launch
from slurm_cluster import PrivateSlurm, unavailable

SCRIPT = ROOT / "jobs" / "slurm.sh"
PARSPH = Path(sys.executable).with_name("parsph")
SHORT = ["--set", "initial.n=12", "--set", "run.t_end=0.05", "--set", "run.log_every=1",
         "--set", "run.output_every=0"]
#: a run of many steps: its length is set for the speed of the machine (_calibrated)
LONG = ["--set", "initial.n=12", "--set", "run.t_end=100", "--set", "run.log_every=10",
        "--set", "run.output_every=0"]
#: seconds of stepping, timed on an idle machine, of the long chains. The first
#: two-minute job is signalled 30-90 s after its start (--signal=B:USR1@30, sent up to
#: 60 s early), and it shares the two cores with the scancel chain's two ranks, which
#: run the same steps at the same time: so it steps at most half as fast as idle (five
#: times slower, 33 against 6.3 ms a step, as measured here), and 45 idle seconds take
#: more than the 90 s it may have. If it ever were not cut, _check_chains fails.
RUN_SECONDS = 45.0
DEADLINE = 900.0   # s for all the scenarios together (they take about 330 s here)


@dataclass
class Scenario:
    name: str
    sets: list[str]
    sbatch: list[str]
    cwd: Path
    cache: str | None          # NUMBA_CACHE_DIR given to the job, or None: its own
    out: Path = None
    first: str = ""
    signalled: bool = False
    logs: list[Path] = field(default_factory=list)

    def log_text(self) -> str:
        return "".join(p.read_text(errors="replace") for p in self.logs if p.exists())


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    why = unavailable()
    if why:
        pytest.skip(why)
    with PrivateSlurm(tmp_path_factory.mktemp("slurm")) as slurm:
        yield slurm


def _reference(tmp: Path, name: str, sets: list[str]) -> subprocess.Popen:
    """An uninterrupted serial run, in the background (ranks do not change the bits)."""
    out = tmp / f"ref-{name}"
    return subprocess.Popen([str(PARSPH), "run", "sedov", "--out", str(out), "--quiet"] + sets,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _calibrated(tmp: Path) -> list[str]:
    """LONG with RUN_SECONDS of steps at today's speed of this machine, so that the first
    two-minute job is always cut and the chain stays short. The steps are timed on two
    ranks, as the jobs run them: one rank takes other, faster paths (kept pairs, no
    ghosts), so its step time would give a chain many times too long."""
    out = tmp / "calibrate"
    r = launch.run_ranks(2, [str(PARSPH), "run", "sedov", "--out", str(out), "--quiet",
                             "--set", "run.max_steps=40"] + LONG, timeout=300)
    assert r.returncode == 0, r.stderr
    step_s = np.loadtxt(out / "timing.csv", delimiter=",", skiprows=1, usecols=3)[5:].mean()
    steps = int(np.clip(RUN_SECONDS / step_s, 200, 20000))
    return LONG + ["--set", f"run.max_steps={steps}"]


def _same_final_state(ref: Path, got: Path) -> None:
    snaps = sorted(p.name for p in ref.glob("snap_*.h5"))
    assert snaps == sorted(p.name for p in got.glob("snap_*.h5")), (snaps, list(got.iterdir()))
    with h5py.File(ref / snaps[-1]) as a, h5py.File(got / snaps[-1]) as b:
        for ds in a["PartType0"]:
            assert np.array_equal(a["PartType0"][ds][...], b["PartType0"][ds][...]), ds


def _submit(cluster: PrivateSlurm, sc: Scenario, shared_cache: Path) -> None:
    env = dict(cluster.env, SCENE="sedov", OUT=str(sc.out), EXTRA=" ".join(sc.sets),
               OMPI_MCA_mpi_yield_when_idle="1")
    env.pop("NUMBA_CACHE_DIR", None)
    if sc.cache is not None:
        env["NUMBA_CACHE_DIR"] = str(shared_cache)
    if PARSPH != ROOT / ".venv" / "bin" / "parsph":
        env["PARSPH"] = str(PARSPH)
    script = "jobs/slurm.sh" if sc.cwd == ROOT else str(SCRIPT)
    r = cluster.run("sbatch", f"--job-name={sc.name}", *sc.sbatch, script, cwd=sc.cwd, env=env)
    assert r.returncode == 0, r.stderr
    sc.first = r.stdout.split()[-1]


def _job_ids(sc: Scenario) -> list[str]:
    return re.findall(r"Submitted batch job (\d+)", sc.log_text())


def _find_logs(sc: Scenario, log_dir: Path) -> None:
    sc.logs = sorted(log_dir.glob(f"{sc.name}-*.log"), key=lambda p: int(p.stem.split("-")[-1]))


def test_job_chains_on_a_real_slurm(cluster, tmp_path, checkout_numba_cache):
    long = _calibrated(tmp_path)
    shared = checkout_numba_cache
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    logs = tmp_path / "logs"
    logs.mkdir()
    pattern = f"--output={logs}/%x-%j.log"
    scenarios = [
        Scenario("ends", SHORT, ["--ntasks=2", "--time=10", pattern], elsewhere, "shared"),
        # long: a short run can end between "step 10" in its log and the signal
        Scenario("scancel", long, ["--ntasks=2", "--time=10", "--account=parsphtest", pattern],
                 ROOT, "shared"),
        Scenario("timelimit", long, ["--ntasks=2", "--time=2", "--signal=B:USR1@30", pattern],
                 elsewhere, "shared"),
        Scenario("warmup", SHORT, ["--ntasks=2", "--time=10", pattern], elsewhere, None),
    ]
    t0 = time.monotonic()
    for sc in scenarios:
        sc.out = tmp_path / f"run-{sc.name}"
        _submit(cluster, sc, shared)
    refs = {"short": _reference(tmp_path, "short", SHORT), "long": _reference(tmp_path, "long", long)}
    pending = {sc.name for sc in scenarios}
    while pending and time.monotonic() - t0 < DEADLINE:
        time.sleep(2)
        for sc in scenarios:
            _find_logs(sc, logs)
            text = sc.log_text()
            if sc.name == "scancel" and not sc.signalled and re.search(r"step +10 ", text):
                cluster.run("scancel", "--signal=USR1", "--batch", sc.first)
                sc.signalled = True
            if sc.name == "warmup" and not sc.signalled and "warming it" in text:
                time.sleep(3)
                cluster.run("scancel", "--signal=USR1", "--batch", sc.first)
                sc.signalled = True
            if sc.name in pending and not cluster.jobs(sc.name):
                pending.discard(sc.name)
    elapsed = time.monotonic() - t0
    report = "\n\n".join(f"=== {sc.name}\n{sc.log_text()}" for sc in scenarios)
    assert not pending, f"still queued after {elapsed:.0f} s: {pending}\n{report}\n{cluster.log_tail()}"
    print(f"the Slurm scenarios took {elapsed:.0f} s")
    for ref in refs.values():
        assert ref.wait(timeout=600) == 0, ref.stderr.read()
    by_name = {sc.name: sc for sc in scenarios}
    for sc in scenarios:
        status = (sc.out / "run_status.json")
        assert status.exists() and '"stopped": "end"' in status.read_text(), \
            f"{sc.name}: no end\n{sc.log_text()}"
        _same_final_state(tmp_path / ("ref-long" if sc.sets is long else "ref-short"), sc.out)
        assert "OPAL ERROR" not in sc.log_text(), sc.log_text()
    _check_chains(cluster, by_name)


def _job(cluster: PrivateSlurm, job_id: str) -> dict[str, str]:
    from parsph.jobs import parse_scontrol

    return parse_scontrol(cluster.run("scontrol", "show", "job", "-o", job_id).stdout)


def _check_chains(cluster: PrivateSlurm, sc: dict[str, Scenario]) -> None:
    assert _job_ids(sc["ends"]) == [], "a run that ends submits nothing"
    for name in ("scancel", "timelimit", "warmup"):
        ids = _job_ids(sc[name])
        assert ids, f"{name}: no next job\n{sc[name].log_text()}"
        first, later = _job(cluster, sc[name].first), [_job(cluster, i) for i in ids]
        for job in later:   # the same resources as the user's sbatch line asked for
            for key in ("NumTasks", "TimeLimit", "Partition", "Account", "WorkDir", "JobName"):
                assert job[key] == first[key], (name, key, job[key], first[key])
            assert job["Command"] == first["Command"] == str(SCRIPT), (job["Command"], SCRIPT)
            assert job["StdOut"].endswith(f"{name}-{job['JobId']}.log"), job["StdOut"]
    assert _job(cluster, sc["scancel"].first)["Account"] == "parsphtest"
    tl = sc["timelimit"].log_text()
    assert "warning signal (USR1) during the run" in tl, tl
    lead = re.search(r"--signal=B:USR1@(\d+)", tl)
    assert lead and 30 <= int(lead.group(1)) <= 60, tl   # as measured, at most half the limit
    wl = sc["warmup"].log_text()
    assert "warning signal (USR1) during the warm-up" in wl, wl
    caches = re.findall(r"numba cache (\S+);", wl)
    assert len(caches) >= 2 and len(set(caches)) == len(caches), caches  # one per job
    assert all(c.endswith(f"numba-parsph-{i}") for c, i in zip(caches, [sc["warmup"].first]
                                                             + _job_ids(sc["warmup"]))), caches
    assert not any(Path(c).exists() for c in caches), "the per-job caches are removed"
    shared = re.findall(r"numba cache (\S+);", sc["ends"].log_text())
    assert shared and Path(shared[0]).exists(), "a cache the user gave is kept"
