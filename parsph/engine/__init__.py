"""The engine: a scene's effects on the ranks of a communicator, stepped in time.

Its rooms, each with one job:

* ``loop``       :class:`Simulation`: puts the parts together; the step loop and signals
* ``assembly``   the fields a scene needs, its initial particles, the pipeline listing
* ``order``      the key cube, the canonical sort, migration, the tree of own particles
* ``workstore``  the halo: own rows plus ghosts for the neighbour stages
* ``evaluate``   one force evaluation (stage order) and the time-step criteria
* ``blocksteps`` the block-step limiter's minima over neighbours
* ``context``    what the stages of one evaluation share
* ``views``      the narrow faces integrators and output receive
* ``health``     diagnoses that stop a run (dt collapse, non-finite values)
* ``restart``    checkpoint state in and out
"""
from parsph.engine.context import ForceContext
from parsph.engine.loop import RunResult, Simulation

__all__ = ["ForceContext", "RunResult", "Simulation"]
