"""Starting parsph processes as a fresh MPI job: the one place that spells the
``mpirun`` command line and its environment.

``parsph bench --scaling/--volume``, ``parsph study --ranks`` and the tests
that run the command line on several ranks all go through here.
"""
from __future__ import annotations

import os
import shutil
import subprocess

from parsph.errors import ParsphError

#: OpenMPI refuses to start as root without both of these (harmless for other users)
ROOT_CONSENT = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}


def mpirun() -> str | None:
    """The ``mpirun`` on the PATH (OpenMPI's own name first), or None."""
    return shutil.which("mpirun.openmpi") or shutil.which("mpirun")


def mpirun_command(ranks: int, argv: list[str]) -> list[str]:
    """``argv`` as a job of ``ranks`` processes (oversubscribed: more ranks than cores
    is allowed); one rank runs ``argv`` as it is, without mpirun."""
    if ranks <= 1:
        return list(argv)
    exe = mpirun()
    if exe is None:
        raise ParsphError(f"running on {ranks} ranks needs mpirun on the PATH")
    return [exe, "--oversubscribe", "-n", str(ranks)] + list(argv)


def launch_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """This process's environment with the root consent of OpenMPI (and ``extra``)."""
    return {**os.environ, **ROOT_CONSENT, **(extra or {})}


def start_ranks(ranks: int, argv: list[str], **popen) -> subprocess.Popen:
    """Start ``argv`` on ``ranks`` processes without waiting (keywords go to Popen)."""
    popen.setdefault("env", launch_env())
    return subprocess.Popen(mpirun_command(ranks, argv), **popen)


def run_ranks(ranks: int, argv: list[str], **run) -> subprocess.CompletedProcess:
    """Run ``argv`` on ``ranks`` processes to the end, output captured as text
    (keywords go to subprocess.run, e.g. timeout)."""
    run.setdefault("env", launch_env())
    run.setdefault("capture_output", True)
    run.setdefault("text", True)
    return subprocess.run(mpirun_command(ranks, argv), **run)
