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
:mod:`.scaling` (strong scaling, communication volume and its model),
:mod:`.block` (block against global time steps), :mod:`.record` (JSON and the
energy error).
"""
from parsph.bench.block import block_bench
from parsph.bench.scaling import (LINK_BYTES_PER_S, PROJECT_PARTICLES, PROJECT_RANKS,
                                  scaling_bench, volume_bench, volume_model)
from parsph.bench.single import CASES, DEFAULT_N, LATTICE, run_bench
from parsph.bench.sizes import size_bench
from parsph.bench.snapshot import snapshot_bench

__all__ = ["CASES", "DEFAULT_N", "LATTICE", "LINK_BYTES_PER_S", "PROJECT_PARTICLES",
           "PROJECT_RANKS", "block_bench", "run_bench", "scaling_bench", "size_bench",
           "snapshot_bench", "volume_bench", "volume_model"]
