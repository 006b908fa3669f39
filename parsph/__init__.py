"""parsph: smoothed particle hydrodynamics with self-gravity on MPI ranks."""
__version__ = "0.1.0"

from parsph import numba_cache as _numba_cache  # noqa: E402

_numba_cache.refresh()  # before any kernel loads from the cache
