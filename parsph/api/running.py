"""``parsph.run``: a scene run to its end, in this process on one rank or as an MPI
job on several (through the project's one launcher), with the log and the
progress bar of ``parsph run``; it returns the run folder."""
from __future__ import annotations

import codecs
import os
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from parsph.api.folder import RunFolder
from parsph.api.scene import Scene
from parsph.errors import ParsphError, RunError, SceneError

#: the environment variable of the progress bar: 1 always, 0 never, unset on a terminal
PROGRESS_ENV = "PARSPH_PROGRESS"
#: the exit codes of ``parsph run`` and the exceptions they stand for
EXIT_ERRORS = {SceneError.exit_code: SceneError, RunError.exit_code: RunError}


def run(scene: Scene | str | Path, ranks: int = 1, out: str | Path | None = None,
        quiet: bool = False, overwrite: bool = False, prepare: bool = True,
        progress: bool | None = None) -> RunFolder:
    """Run ``scene`` (a :class:`Scene`, a catalogue name or a TOML file) to its end.

    ``ranks`` = 1 runs in this process; more start ``mpirun -n ranks`` (the same
    bits either way); a script that itself runs under ``mpirun`` runs on its
    own ranks. ``out`` is the run folder (default ``runs/<run.name>``);
    an earlier run there is an error unless ``overwrite``. ``prepare`` False
    fails on a missing glass or relaxed star instead of making it. ``progress``
    forces the progress bar on or off (default: on a terminal). Errors are the
    one-line exceptions of ``parsph run`` (SceneError, RunError)."""
    scene = scene if isinstance(scene, Scene) else Scene(scene)
    if isinstance(ranks, bool) or not isinstance(ranks, int) or ranks < 1:
        raise ParsphError(f"ranks = {ranks!r}: expected a whole number of ranks, at least 1")
    for name, flag in (("quiet", quiet), ("overwrite", overwrite), ("prepare", prepare)):
        if not isinstance(flag, bool):  # overwrite="no" would overwrite
            raise ParsphError(f"{name} = {flag!r}: expected True or False")
    if out is not None and (not isinstance(out, (str, Path)) or str(out) == ""):
        raise ParsphError(f"out = {out!r}: the path of the run's folder")
    out = Path(out) if out is not None else Path("runs") / scene.name
    if not overwrite:  # before a job starts, not in its output
        from parsph.io.run_folder import check_fresh

        check_fresh(out)
    with _progress(progress):
        comm = _own_job(ranks)
        if comm is not None:
            from parsph.prepare import run_scene

            run_scene(scene.validate(), comm, prepare_inputs=prepare, out_dir=out,
                      quiet=quiet, overwrite=overwrite)
        else:
            flags = ["--quiet"] * quiet + ["--overwrite"] * overwrite + \
                ["--no-prepare"] * (not prepare)
            _job(scene, ranks, out, flags)
    return RunFolder(out)


def _own_job(ranks: int):
    """The communicator to run on in this process: one rank alone, or all the ranks
    of a script that itself runs under mpirun; None: start a job of ``ranks``."""
    from parsph.parallel.domain import self_comm, world

    size = world().Get_size()
    if size == 1:
        return self_comm() if ranks == 1 else None
    if ranks not in (1, size):
        raise ParsphError(f"ranks = {ranks}, but this script already runs on {size} MPI "
                          f"ranks: parsph.run runs on those (ranks = 1 or {size})")
    return world()


@contextmanager
def _progress(progress: bool | None):
    """PARSPH_PROGRESS for the run's duration (the run log reads it; a job inherits it)."""
    saved = os.environ.get(PROGRESS_ENV)
    if progress is not None:
        os.environ[PROGRESS_ENV] = "1" if progress else "0"
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop(PROGRESS_ENV, None)
        else:
            os.environ[PROGRESS_ENV] = saved


def _job(scene: Scene, ranks: int, out: Path, flags: list[str]) -> None:
    """``parsph run`` of the scene (written to a temporary TOML file) on ``ranks``
    ranks; its output passes through this process's stdout (a notebook shows it)."""
    from parsph.parallel.launch import launch_env, start_ranks

    # the job writes into a pipe; on a terminal of ours the relay shows its bar
    bar = {PROGRESS_ENV: "1"} if PROGRESS_ENV not in os.environ and sys.stderr.isatty() else {}
    with tempfile.TemporaryDirectory(prefix="parsph-run-") as tmp:
        path = scene.write(Path(tmp) / f"{scene.name}.toml")
        argv = [sys.executable, "-m", "parsph", "run", str(path), "--out", str(out), *flags]
        proc = start_ranks(ranks, argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           env=launch_env(bar))
        try:
            tail = _relay(proc)
        except KeyboardInterrupt:
            proc.terminate()
            proc.wait()
            raise
    if proc.returncode != 0:
        lines = [ln for ln in tail.splitlines() if ln.startswith("parsph: error: ")]
        text = lines[-1].removeprefix("parsph: error: ") if lines else \
            f"the run on {ranks} ranks ended with exit status {proc.returncode}"
        raise EXIT_ERRORS.get(proc.returncode, ParsphError)(text)


def _relay(proc: subprocess.Popen) -> str:
    """Copy the job's output to sys.stdout as it comes; return its last 4,000 characters."""
    decode = codecs.getincrementaldecoder("utf-8")(errors="replace")
    tail = ""
    while chunk := os.read(proc.stdout.fileno(), 4096):
        text = decode.decode(chunk)
        sys.stdout.write(text)
        sys.stdout.flush()
        tail = (tail + text)[-4000:]
    proc.wait()
    return tail
