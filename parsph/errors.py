"""Exceptions that end a run with a one-line message and a known exit code."""


class ParsphError(Exception):
    """A user-facing error: printed as one line, no traceback."""

    exit_code = 1


class SceneError(ParsphError):
    """The scene is invalid: a key, a type, a range or a combination of tables."""

    exit_code = 2


class RunError(ParsphError):
    """The run cannot continue (non-finite values, time step collapse, I/O)."""

    exit_code = 3


class Stopped(ParsphError):
    """A stop signal (SIGTERM, SIGUSR1) ended work of many runs before its end, e.g.
    a study: what was finished is kept, and the command exits non-zero."""

    exit_code = 143  # 128 + SIGTERM, as a process ended by it


class RankError(RuntimeError):
    """The run cannot continue because of a state found on one rank alone (a
    particle off the equation of state's tables). Not a ParsphError, which every
    rank raises together: the command line prints it in one line and ends every
    rank of the job, which would otherwise wait for this one in a collective."""

    exit_code = 3


#: what h5py raises on a damaged file: a bad superblock or a short file (OSError), a
#: broken link table or heap (RuntimeError), an unreadable object header (KeyError), a
#: garbled dataspace or datatype (ValueError, TypeError)
H5_ERRORS = (OSError, RuntimeError, KeyError, ValueError, TypeError)


def h5_why(exc: Exception) -> str:
    """HDF5's words of an H5_ERRORS exception (a KeyError's str() adds quotes)."""
    text = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
    return str(text) or type(exc).__name__


#: the exit status of a command whose output's reader went away (128 + SIGPIPE)
CLOSED_PIPE_STATUS = 141


def output_closed() -> int:
    """What a command does when the reader of its output has gone (``parsph scenes |
    head -1``): the rest of the output goes nowhere, as with any Unix tool, with no
    traceback; returns the exit status."""
    import os
    import sys

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())  # the interpreter's last flush goes nowhere too
    return CLOSED_PIPE_STATUS


def run_command(main) -> int:
    """``main()``, or the exit status of :func:`output_closed` if its reader has gone."""
    try:
        return main()
    except BrokenPipeError:
        return output_closed()
