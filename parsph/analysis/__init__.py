"""Exact solutions and diagnostics used by tests, docs, ``parsph plot`` and ``parsph movie``."""
