"""Exact solutions and diagnostics used by tests, docs and ``parsph plot``."""
