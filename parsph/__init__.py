"""parsph: smoothed particle hydrodynamics with self-gravity on MPI ranks."""
__version__ = "0.1.0"
