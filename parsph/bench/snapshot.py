"""``parsph bench snapshot``: throughput of the collective snapshot writer against
one process writing the same arrays with plain h5py."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from parsph.bench.record import write_json


def snapshot_bench(n_side: int, comm, json_path: str | None) -> dict:
    """Throughput of the collective snapshot writer against one process writing the
    same arrays with plain h5py (both fsynced), on a n_side^3 box."""
    import h5py

    from parsph.engine import Simulation
    from parsph.io.snapshot import PARALLEL_HDF5, snapshot_fields, write_snapshot
    from parsph.scene import load_scene

    scene = load_scene("box", [f"initial.n={n_side}", "run.snapshots=false"])
    with tempfile.TemporaryDirectory(dir=".") as tmp:
        tmp = comm.bcast(tmp, root=0)
        sim = Simulation(scene, comm=comm, out_dir=tmp, quiet=True)
        path = Path(tmp) / "collective.h5"
        comm.Barrier()
        t0 = time.perf_counter()
        write_snapshot(path, sim.view)
        wall = time.perf_counter() - t0
        result = {"case": "snapshot", "particles": sim.store.n, "ranks": comm.Get_size(),
                  "parallel_hdf5": PARALLEL_HDF5}
        if comm.Get_rank() == 0:
            size = path.stat().st_size
            plain = Path(tmp) / "plain.h5"
            t0 = time.perf_counter()
            with h5py.File(plain, "w") as f:
                for name, ds in snapshot_fields(sim.store.names):
                    f.create_dataset(f"PartType0/{ds}", data=sim.store[name])
            fd = os.open(plain, os.O_RDONLY)
            os.fsync(fd)
            os.close(fd)
            serial = time.perf_counter() - t0
            result.update(bytes=size, collective_seconds=wall, collective_MB_s=size / wall / 1e6,
                          serial_seconds=serial, serial_MB_s=plain.stat().st_size / serial / 1e6)
            print(f"bench snapshot: {sim.store.n:,} particles, {size / 1e6:.0f} MB, "
                  f"{comm.Get_size()} rank(s), parallel HDF5 {PARALLEL_HDF5}")
            print(f"  collective writer {result['collective_MB_s']:.0f} MB/s ({wall:.2f} s); "
                  f"plain h5py on one process {result['serial_MB_s']:.0f} MB/s ({serial:.2f} s)")
            write_json(json_path, result)
        comm.Barrier()
    return result
