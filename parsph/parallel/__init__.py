"""Everything that talks MPI. No other package imports mpi4py."""
from parsph.parallel.domain import Domain, self_comm, world

__all__ = ["Domain", "self_comm", "world"]
