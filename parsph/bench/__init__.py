"""``parsph bench``: particle updates per second on standard cases.

hydro_box: 3D periodic box, 40^3 = 64,000 particles (perturbed lattice with
small random velocities), N_N = 50, M4 kernel, Monaghan-Gingold viscosity, all
particles active, one step = h + neighbours + density + force + KDK.
sedov: the 3D blast on 32^3; evrard: 51,000-particle collapse with gravity and
hydro; plummer: 100,000-particle Plummer sphere, gravity only (kernel softening).
Compilation is excluded (one untimed warm-up step) and reported separately;
the accuracy of the run is reported beside the speed (the relative change of
the total energy over the timed steps, and for gravity the rms force error).

This package only gathers the benches, one job a module: :mod:`.single` (one
case), :mod:`.snapshot` (the writer), :mod:`.sizes` (cost against N),
:mod:`.scaling` (strong scaling), :mod:`.volume` (bytes, messages and memory
per rank against the rank count), :mod:`.comm_model` (their laws, the
projection and the particles-per-rank threshold), :mod:`.traffic` (one rank's
bytes, messages and memory),
:mod:`.block` (block against global time steps), :mod:`.record` (JSON and the
energy error).
"""
from parsph.bench.block import block_bench
from parsph.bench.scaling import scaling_bench
from parsph.bench.single import CASES, DEFAULT_N, LATTICE, run_bench
from parsph.bench.sizes import size_bench
from parsph.bench.snapshot import snapshot_bench
from parsph.bench.volume import volume_bench
from parsph.bench.comm_model import (LATENCY_S, LINK_BYTES_PER_S, PROJECT_PARTICLES,
                                       PROJECT_RANKS, particles_per_rank_threshold,
                                       volume_model)

__all__ = ["CASES", "DEFAULT_N", "LATENCY_S", "LATTICE", "LINK_BYTES_PER_S",
           "PROJECT_PARTICLES", "PROJECT_RANKS", "block_bench", "particles_per_rank_threshold",
           "run_bench", "scaling_bench", "size_bench", "snapshot_bench", "volume_bench",
           "volume_model"]
