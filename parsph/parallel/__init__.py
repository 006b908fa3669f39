"""Everything that talks MPI. No other package imports mpi4py."""
from parsph.parallel.domain import Domain, world

__all__ = ["Domain", "world"]
