"""Initial conditions from a file are read per rank: a bad value in one rank's
rows ends every rank with the same SceneError, naming its global index (the
other ranks must not wait for it in the first collective)."""
from pathlib import Path

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsph.engine import Simulation
from parsph.errors import SceneError
from parsph.scene import build_scene
from parsph.scene.load import read_toml, resolve

N = 100
BAD = 77  # in the last rank's rows for 2 and 3 ranks


def every_ranks_error(comm, tmp_path_factory, change) -> str:
    """The SceneError every rank raises for an IC file changed by ``change(pos, ids)``."""
    path = str(tmp_path_factory.mktemp("ics") / "ics.h5") if comm.Get_rank() == 0 else None
    path = Path(comm.bcast(path, root=0))
    if comm.Get_rank() == 0:
        pos = np.random.default_rng(1).uniform(size=(N, 3))
        ids = np.arange(N, dtype=np.int64)
        change(pos, ids)
        with h5py.File(path, "w") as f:
            g = f.create_group("PartType0")
            g["Coordinates"] = pos
            g["Velocities"] = np.zeros((N, 3))
            g["Masses"] = np.full(N, 1.0 / N)
            g["InternalEnergy"] = np.ones(N)
            g["ParticleIDs"] = ids
    comm.Barrier()
    assert BAD >= (comm.Get_size() - 1) * N // comm.Get_size()  # only the last rank reads it
    raw = read_toml(resolve("box"))
    raw["initial"] = {"kind": "file", "file": str(path)}
    with pytest.raises(SceneError) as info:
        Simulation(build_scene(raw), comm=comm, out_dir=None, quiet=True)
    message = str(info.value)
    assert comm.allgather(message) == [message] * comm.Get_size()
    return message


@pytest.mark.mpi(min_size=2)
def test_a_nan_in_one_ranks_rows_is_every_ranks_error(tmp_path_factory):
    message = every_ranks_error(MPI.COMM_WORLD, tmp_path_factory,
                                lambda pos, ids: pos.__setitem__((BAD, 1), np.nan))
    assert f"/PartType0/Coordinates has non-finite values; the first at index {BAD}" in message


@pytest.mark.mpi(min_size=2)
def test_an_id_repeated_across_ranks_is_found_without_reading_all(tmp_path_factory):
    """ID 3 at index 3 (rank 0's rows) and again at BAD (the last rank's)."""
    message = every_ranks_error(MPI.COMM_WORLD, tmp_path_factory,
                                lambda pos, ids: ids.__setitem__(BAD, 3))
    assert "/PartType0/ParticleIDs has duplicates; the first is ID 3 at index 3" in message
