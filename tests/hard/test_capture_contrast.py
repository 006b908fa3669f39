"""Extreme mass ratio: the capture encounter with a Jupiter-mass protoplanet
(1:1000, particle masses 1:250) through pericentre, serially at a quarter of
the catalogue resolution (1,000 + 250 particles, opening angle 0.3).

Bounds are the measured values with margin (docs/capture.md): the run stays
finite with u, rho > 0, total energy is conserved to 1e-3, angular momentum
to 1e-2 of the (small) orbital value, and the protoplanet keeps a dense core
that leaves pericentre on a prograde spin.

Measured: |dE/E| 1.8e-4, |dL|/L 5.1e-3, closest approach 0.774 au at t = 4.5,
spin 2.6e-6, 14% of the protoplanet beyond two radii, peak density 0.31 of
its start (about 25 s)."""
import numpy as np
import pytest

from parsph.analysis.encounter import encounter_track
from parsph.analysis.errors import read_diagnostics

pytestmark = pytest.mark.hard

SETS = ["initial.n_1=1000", "initial.n_2=250", "initial.mass_2=0.001", "initial.radius_2=0.05",
        "gravity.theta=0.3", "run.t_end=6.0", "run.output_every=0.5"]


def test_jupiter_mass_capture_is_stable(run, tmp_path):
    sim = run("capture", SETS)
    s = sim.store
    for f in ("pos", "vel", "u", "rho", "h"):
        assert np.all(np.isfinite(s[f])), f
    assert s["u"].min() > 0 and s["rho"].min() > 0
    d = read_diagnostics(tmp_path)
    energy = np.max(np.abs(d["E_tot"] / d["E_tot"][0] - 1))
    L = np.max(np.sqrt(d["Lx"] ** 2 + d["Ly"] ** 2 + (d["Lz"] - d["Lz"][0]) ** 2)) \
        / abs(d["Lz"][0])
    p = sim.scene.initial
    track = encounter_track(sorted(tmp_path.glob("snap_*.h5")), p.n_1, p.radius_1, p.radius_2)
    i = int(np.argmin(track["separation"]))
    planet = s["id"] >= p.n_1
    print(f"1:1000 capture: |dE/E| {energy:.2e}, |dL|/L {L:.2e}, closest "
          f"{track['separation'][i]:.3f} at t {track['t'][i]}, spin_2 {track['spin_2'][-1]:.2e},"
          f" outside 2 R_2 {track['outside_2'][-1]:.3f}, planet rho_max "
          f"{s['rho'][planet].max():.3g}")
    assert energy < 1e-3
    assert L < 1e-2
    assert track["separation"][i] < 1.3 * p.pericentre and track["separation"][-1] > 1.0
    assert track["spin_2"][-1] > 0
    # a dense core survives the tides: the protoplanet's peak SPH density falls from
    # 9.9 to 3.0 (0.31 of its start) by t = 6 as the stretched core expands, no further
    from parsph.io.snapshot import read_snapshot

    first = read_snapshot(sorted(tmp_path.glob("snap_*.h5"))[0])
    start = first["Density"][first["ParticleIDs"] >= p.n_1].max()
    assert s["rho"][planet].max() > 0.2 * start
    # what it keeps: the report's self-bound mass falls below one as the tail is stripped,
    # and matches the mass left within two radii to a few per cent
    from parsph.analysis.encounter import protoplanet_report

    report = protoplanet_report(tmp_path)
    bound = np.array([r["bound_2"] for r in report])
    print("self-bound fraction of the protoplanet:", np.round(bound, 3).tolist())
    assert bound[0] == 1.0 and 0.5 < bound[-1] < 0.99
    assert abs(bound[-1] - (1 - report[-1]["outside_2"])) < 0.1
    assert all(r["bound_2_with_u"] <= r["bound_2"] for r in report)
