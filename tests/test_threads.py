"""[run] threads: the threaded kernels (neighbour search, density, force, gravity
walks) give the one-thread run's bits on scenes that use each of them."""
import numba
import numpy as np
import pytest

from conftest import by_id


@pytest.mark.parametrize("scene,sets", [
    ("box", ["initial.n=16"]),  # periodic hydro
    ("evrard", ["initial.n=2000"]),  # gravity + hydro, Balsara
    ("noh", ["initial.n=3000"]),  # reconstruction + conductivity
    ("evrard", ["initial.n=2000", "integrator.block_levels=3"]),  # active subsets
    ("evrard", ["initial.n=2000", "hydro.formulation=gradh"]),  # grad-h, softening terms
])
def test_threads_give_the_same_bits(run, scene, sets):
    assert numba.config.NUMBA_NUM_THREADS >= 2, "the test machine has two cores"
    base = sets + ["run.max_steps=5", "run.output_every=0", "run.snapshots=false"]
    one = run(scene, base + ["run.threads=1"])
    two = run(scene, base + ["run.threads=2"])
    assert one.dt_history == two.dt_history
    for f in ("pos", "vel", "h", "rho"):
        assert np.array_equal(by_id(one, f), by_id(two, f)), f


def test_too_many_threads_is_a_scene_error(run):
    from parsph.errors import SceneError

    with pytest.raises(SceneError, match="run.threads"):
        run("box", ["initial.n=8", f"run.threads={numba.config.NUMBA_NUM_THREADS + 1}"])
