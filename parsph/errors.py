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
