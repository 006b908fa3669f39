"""The capture encounter on several ranks: the star and the 10-Jupiter-mass
protoplanet of the catalogue scene (at a quarter of its resolution) through
pericentre and on, with total energy and angular momentum conserved.

Measured at -n 2 (1,000 + 250 particles, to t = 6.5): see docs/capture.md."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.analysis.encounter import encounter_track
from parsph.analysis.errors import read_diagnostics
from parsph.prepare import simulation
from parsph.ics.encounter import time_to_pericentre
from parsph.scene import load_scene

SETS = ["initial.n_1=1000", "initial.n_2=250", "gravity.theta=0.3", "run.t_end=6.5",
        "run.output_every=0.25"]


@pytest.mark.mpi(min_size=2)
def test_capture_through_pericentre(tmp_path_factory):
    comm = MPI.COMM_WORLD
    if comm.Get_size() != 2:
        pytest.skip("run at -n 2 (the other rank counts are covered bitwise elsewhere)")
    tmp = tmp_path_factory.mktemp("capture") if comm.Get_rank() == 0 else None
    tmp = comm.bcast(tmp)
    scene = load_scene("capture", SETS)
    sim = simulation(scene, comm=comm, out_dir=tmp, quiet=True)
    sim.run()
    comm.Barrier()
    p = scene.initial
    d = read_diagnostics(tmp)
    energy = np.abs(d["E_tot"] / d["E_tot"][0] - 1)
    L = np.sqrt(d["Lx"] ** 2 + d["Ly"] ** 2 + (d["Lz"] - d["Lz"][0]) ** 2) / abs(d["Lz"][0])
    track = encounter_track(sorted(tmp.glob("snap_*.h5")), p.n_1, p.radius_1, p.radius_2)
    t_peri = time_to_pericentre(p.pericentre, p.eccentricity, p.separation,
                                p.mass_1 + p.mass_2)
    closest = track[np.argmin(track["separation"])]
    if comm.Get_rank() == 0:
        print(f"capture -n 2: |dE/E| {energy.max():.2e}, |dL|/L {L.max():.2e}, closest "
              f"{closest['separation']:.3f} at t {closest['t']:.2f} (point masses: "
              f"{p.pericentre} at {t_peri:.2f}), spin_2 {track['spin_2'][-1]:.2e}, "
              f"outside 2 R_2 {track['outside_2'][-1]:.3f}")
    assert energy.max() < 0.01
    assert L.max() < 1e-3
    # through pericentre and beyond: the bodies came close and separate again
    assert abs(closest["t"] - t_peri) < 0.5 and closest["separation"] < 1.3 * p.pericentre
    assert track["separation"][-1] > 1.5 * closest["separation"]
    # the tides spin the protoplanet up in the sense of the orbit
    assert track["spin_2"][-1] > 0.0
