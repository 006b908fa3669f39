"""A relaxed star prepared collectively on the job's ranks is the same file,
bit for bit, as one prepared on one rank, and it is written once, by rank 0,
through a temporary file."""
import filecmp

import h5py
import numpy as np
import pytest
from mpi4py import MPI

import parsph.prepare.glass as prepare_glass
import parsph.prepare.star as prepare_star
from parsph.ics import requirements
from parsph.prepare import prepare
from parsph.scene import load_scene

#: 300 particles (from a 631-particle glass), relaxed for 0.5 t_dyn
SETS = ["initial.n=300", "initial.relax=0.5"]


def _recording(monkeypatch, module, name, calls):
    original = getattr(module, name)

    def record(*args, **kwargs):
        calls.append(name)
        original(*args, **kwargs)

    monkeypatch.setattr(module, name, record)


@pytest.mark.mpi(min_size=2)
def test_relaxed_star_same_bits_on_any_rank_count_written_once(tmp_path_factory, monkeypatch):
    comm = MPI.COMM_WORLD
    rank = comm.Get_rank()
    root = comm.bcast(tmp_path_factory.mktemp("prepare") if rank == 0 else None)
    calls = []
    _recording(monkeypatch, prepare_star, "write_relaxed", calls)
    _recording(monkeypatch, prepare_glass, "write_glass", calls)
    monkeypatch.setenv("PARSPH_CACHE", str(root / "all"))
    scene = load_scene("polytrope", SETS)
    prepare(scene, comm)
    # every rank sees the stored star once prepare returns
    paths = [r.path for r in requirements(scene)]
    assert len(paths) == 1 and paths[0].exists()
    # one writer: rank 0 wrote the glass and the star, the other ranks nothing
    everyone = comm.allgather(calls)
    assert everyone[0] == ["write_glass", "write_relaxed"]
    assert all(c == [] for c in everyone[1:])
    # the same relaxation on one rank, into its own cache
    if rank == 0:
        monkeypatch.setenv("PARSPH_CACHE", str(root / "one"))
        prepare(load_scene("polytrope", SETS), MPI.COMM_SELF)
        found = sorted(p.relative_to(root / "one") for p in (root / "one").rglob("*") if p.is_file())
        assert sorted(p.relative_to(root / "all") for p in (root / "all").rglob("*")
                      if p.is_file()) == found  # the same names, no temporary files
        assert len(found) == 2
        for rel in found:
            assert filecmp.cmp(root / "one" / rel, root / "all" / rel, shallow=False), rel
        with h5py.File(root / "one" / found[1]) as a, h5py.File(root / "all" / found[1]) as b:
            for ds in ("Coordinates", "Density", "VirialHistory"):
                assert np.array_equal(a[ds][...], b[ds][...]), ds
            assert a.attrs["steps"] == b.attrs["steps"] > 0
    comm.Barrier()
