"""Cached kernels are dropped when any parsph source changes (numba alone would
keep a kernel whose inlined helpers in another module were edited)."""
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from parsph import numba_cache
from parsph import warmup as warmup_mod


def test_stale_kernels_are_dropped_once(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    dirs = numba_cache.cache_dirs()
    physics = next(d for d in dirs if d.name.startswith("physics_"))
    physics.mkdir(parents=True)
    stale = [physics / "hydro.hydro_force-26.py311.nbi",
             physics / "hydro.hydro_force-26.py311.1.nbc"]
    other = physics / "notes.txt"
    for f in stale + [other]:
        f.write_text("x")
    (tmp_path / numba_cache.STAMP).write_text("a digest of other sources")
    assert numba_cache.refresh() is True
    assert not any(f.exists() for f in stale) and other.exists()
    assert (tmp_path / numba_cache.STAMP).read_text() == numba_cache.source_digest()
    stale[0].write_text("x")  # compiled again from the current sources: kept
    assert numba_cache.refresh() is False and stale[0].exists()


def test_warmup_parts_cover_every_variant_once(monkeypatch):
    """The two compiling processes run every variant once; a rank under an MPI
    launcher runs them itself."""
    from parsph import warmup

    items = warmup.every_item()
    variants = sorted(i for i in items if not isinstance(i, str))
    assert variants == list(range(len(warmup.VARIANTS)))
    assert sorted(i for i in items if isinstance(i, str)) == sorted(warmup.KERNEL_SETS)
    for name in warmup.LAUNCHER_MARKS:
        monkeypatch.delenv(name, raising=False)
    assert not warmup.under_launcher()
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
    assert warmup.under_launcher()


def test_warmup_jobs_must_be_positive(capsys):
    from parsph.cli import main

    for bad in ("0", "-1", "two"):
        with pytest.raises(SystemExit) as exc:
            main(["warmup", "--jobs", bad])
        assert exc.value.code == 2
        assert "--jobs" in capsys.readouterr().err


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_stopped_warmup_leaves_no_compiling_process(tmp_path, sig):
    """A job script stops the warm-up at a warning and removes its own cache: the
    compiling processes end with the warm-up and write nothing after."""
    cache = tmp_path / "numba"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    for name in warmup_mod.LAUNCHER_MARKS:
        env.pop(name, None)
    proc = subprocess.Popen([sys.executable, "-m", "parsph", "warmup", "--jobs", "2"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not list(cache.rglob("*.nbi")) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)  # the parts are compiling
    assert proc.poll() is None, "the warm-up ended before it could be stopped"
    proc.send_signal(sig)
    proc.wait(timeout=30)
    time.sleep(1.0)
    shutil.rmtree(cache)
    time.sleep(3.0)
    assert not cache.exists(), "a compiling process outlived the warm-up"


def test_kernels_compile_once_for_all_their_callers(tmp_path):
    """All rows and block-step subsets, every set of optional density outputs, and the
    serial and threaded callers share one compiled signature of each big kernel (a
    None flag array, a literal 0 or 64, an optional output or a 1-d u beside 2-d
    velocities used to compile it again).
    An empty cache of its own: kernels loaded with their cached callers list none."""
    code = """
import numpy as np
from parsph import warmup
from parsph.integrate import block_arrays
from parsph.parallel import halo
from parsph.physics import density, gradh, gravity_sums
from parsph.tree import groups, kept_pairs, selection, skin_lists
warmup.run_part([3, 8, 10, "parallel"])
kernels = [density._density_sum_range, density._optional_terms, kept_pairs._keep_of_groups,
           gravity_sums._walk_range, gravity_sums._sum_group, selection.select_kth,
           selection.select_near, skin_lists._skin_range, groups.group_box,
           groups.groups_of_range, gradh._newton, halo._box_gap2, block_arrays.kick_rows,
           block_arrays.predict_all]
print(' '.join(str(len(k.signatures)) for k in kernels))
"""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=600, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split()[-14:] == ["1"] * 14, p.stdout
