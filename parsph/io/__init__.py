"""Snapshots, diagnostics and the run folder."""
