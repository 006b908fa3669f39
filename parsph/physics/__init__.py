"""Physics effects, one module each. See :mod:`parsph.effects` for the interface."""
