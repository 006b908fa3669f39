"""The Python face of parsph: :class:`Scene`, :func:`run` and :func:`load`, exported
as ``parsph.Scene``, ``parsph.run`` and ``parsph.load`` (docs/python.md).

The parts: :mod:`~parsph.api.scene` (a scene to change, check and write back),
:mod:`~parsph.api.snapshot` (one snapshot with named fields in units),
:mod:`~parsph.api.folder` (a run folder: its snapshots and diagnostics, and
:func:`load`) and :mod:`~parsph.api.running` (:func:`run`).
"""
