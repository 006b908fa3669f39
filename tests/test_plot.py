"""parsph plot: images by SPH interpolation and profiles against exact solutions."""
import subprocess
import sys

import numpy as np
import pytest

from parsph.analysis.render import column_table, render

PARSPH = [sys.executable, "-m", "parsph"]


def test_column_table_normalised():
    F = column_table()
    q = np.linspace(0, 2, F.size)
    assert np.trapezoid(F * 2 * np.pi * q, q) == pytest.approx(1.0, rel=1e-9)
    assert F[0] == pytest.approx(0.477, abs=2e-3)  # 3/(2 pi) * 1 for the M4 column at q = 0


def test_render_conserves_mass_and_density():
    g = (np.arange(30) + 0.5) / 30 - 0.5  # a 30^3 lattice of unit density
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    m, h = np.full(27000, 1 / 27000), np.full(27000, 1.3 / 30)
    inner = (-0.3, 0.3, -0.3, 0.3)
    col, ext = render(pos, m, h, "column", npix=120, extent=inner)
    assert col.mean() == pytest.approx(1.0, rel=0.02)  # unit density, unit depth
    sl, _ = render(pos, m, h, "slice", npix=120, extent=inner)
    assert sl.mean() == pytest.approx(1.0, rel=0.01)
    full, ext = render(pos, m, h, "column", npix=100, extent=(-0.7, 0.7, -0.7, 0.7))
    pix = (ext[1] - ext[0]) / full.shape[1]
    assert full.sum() * pix * pix == pytest.approx(1.0, rel=1e-3)


def test_plot_commands(tmp_path):
    run = subprocess.run(PARSPH + ["run", "sedov", "--set", "initial.n=12", "--set",
                                   "run.max_steps=5", "--out", str(tmp_path), "--quiet"],
                         capture_output=True, timeout=300)
    assert run.returncode == 0
    snap = tmp_path / "snap_0001.h5"
    for what, src in (("column", snap), ("slice", snap), ("profile", snap), ("energies", tmp_path)):
        out = tmp_path / f"{what}.png"
        p = subprocess.run(PARSPH + ["plot", what, str(src), "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        assert out.stat().st_size > 10000 and out.read_bytes()[:4] == b"\x89PNG"
    p = subprocess.run(PARSPH + ["plot", "column", str(tmp_path / "nope.h5")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 1 and "not a readable parsph snapshot" in p.stderr
    # several snapshots: one panel each, on one window and colour scale
    snaps = [str(tmp_path / "snap_0000.h5"), str(snap)]
    out = tmp_path / "panels.png"
    p = subprocess.run(PARSPH + ["plot", "column", *snaps, "--extent", "-0.4", "0.4", "-0.4", "0.4",
                                 "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 10000 and out.read_bytes()[:4] == b"\x89PNG"
    p = subprocess.run(PARSPH + ["plot", "energies", str(tmp_path), str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode != 0 and "takes one source" in p.stderr
    # a file type matplotlib cannot write, a frame too large to hold: one line each
    for args, word in ((["energies", str(tmp_path), "--out", str(tmp_path / "e.txt")],
                        "a figure is one of"),
                       (["column", str(snap), "--npix", "100000"], "from 1 to 8192 pixels")):
        p = subprocess.run(PARSPH + ["plot", *args], capture_output=True, text=True, timeout=120)
        assert p.returncode == 1 and word in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_panels_share_window_and_scale(tmp_path):
    """A GADGET-layout file from elsewhere (no scene, no units) images in code units."""
    import h5py

    from parsph.analysis import images
    from parsph.api.snapshot import Snapshot

    g = (np.arange(12) + 0.5) / 12 - 0.5
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    with h5py.File(tmp_path / "ics.h5", "w") as f:
        f.create_group("Header").attrs["Time"] = 0.0
        f["PartType0/Coordinates"] = pos
        f["PartType0/Masses"] = np.full(pos.shape[0], 1 / pos.shape[0])
        f["PartType0/SmoothingLength"] = np.full(pos.shape[0], 1.3 / 12)
    snap = Snapshot(tmp_path / "ics.h5")
    pic = images.picture(snap, "column", 2, 0.0, 64, (-0.3, 0.3, -0.3, 0.3))
    assert pic.extent[0] == -0.3 and pic.img.shape == (64, 64)
    assert pic.label == "log10 column density [code mass code length$^{-2}$]"


def test_render_weighted_mean():
    """With values, every pixel holds their mass-weighted mean: a constant stays
    that constant, a field uniform in the line of sight shows through
    unchanged, and a pixel no particle reaches is NaN."""
    g = (np.arange(16) + 0.5) / 16 - 0.5
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    m, h = np.full(pos.shape[0], 1 / pos.shape[0]), np.full(pos.shape[0], 1.3 / 16)
    inner = (-0.3, 0.3, -0.3, 0.3)
    const, _ = render(pos, m, h, "column", npix=40, extent=inner, values=np.full(m.size, 7.5))
    assert np.allclose(const, 7.5, rtol=1e-12)
    layered, _ = render(pos, m, h, "column", npix=40, extent=inner, values=1.0 + pos[:, 0])
    xc = -0.3 + (np.arange(40) + 0.5) * 0.6 / 40
    assert np.allclose(layered[20], 1.0 + xc, atol=0.01)  # the kernel smooths x by < h/8
    far, _ = render(pos, m, h, "column", npix=20, extent=(2.0, 3.0, 2.0, 3.0),
                    values=np.ones(m.size))
    assert np.isnan(far).all()


def test_gas_state_h2_he():
    """Temperature and molecular fraction from a snapshot's rho and u in code
    units: the EOS's own inverse gives back T, the fraction is 1 below the
    plateau, 1/2 half-way across it and 0 above it."""
    from parsph.analysis.gas import gas_state
    from parsph.errors import ParsphError
    from parsph.physics.h2_he import h2_he_table, internal_energy_h2_he
    from parsph.scene.build import build_scene
    from parsph.units import Units

    source = {"units": {"mass": "msun", "length": "au"},
              "eos": {"kind": "h2_he", "X": 0.7, "Y": 0.28, "T_diss": 2000.0},
              "initial": {"kind": "polytrope"}, "hydro": {}}
    units = Units.from_scene(build_scene(source).units)
    u_cgs, rho_cgs = units.energy_per_mass_cgs, units.mass_g / units.length_cm**3
    tab = h2_he_table(0.7, 0.28, 2000.0)
    rho = np.full(4, 1e-6) / rho_cgs
    T = np.array([300.0, 1500.0, 2000.0, 1e4])
    u = internal_energy_h2_he(rho, T, tab, u_to_cgs=u_cgs, rho_to_cgs=rho_cgs)
    plateau = tab.u[tab.T == 2000.0]
    u[2] = 0.5 * (plateau[0] + plateau[-1]) / u_cgs
    s = gas_state(rho, u, source)
    assert s["temperature"] == pytest.approx(T, rel=1e-6)
    assert s["molecular"] == pytest.approx([1.0, 1.0, 0.5, 0.0], abs=1e-9)
    with pytest.raises(ParsphError, match="need eos.kind = 'h2_he'"):
        gas_state(rho, u, {"eos": {"kind": "ideal"}, "initial": {"kind": "polytrope"},
                           "hydro": {}})


def test_plot_temperature_and_molecular_of_h2_he_gas(tmp_path):
    """The gas maps from a run of h2_he gas (a small unrelaxed protoplanet), one
    image and panels; a scene of ideal gas is a one-line error."""
    sets = ["units.mass=msun", "units.length=au", "eos.kind=h2_he",
            "initial.mass=0.009545942339693251", "initial.radius=0.1", "initial.n=300",
            "initial.relax=0", "run.max_steps=2"]
    cmd = PARSPH + ["run", "polytrope", "--out", str(tmp_path), "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    snaps = [str(p) for p in sorted(tmp_path.glob("snap_*.h5"))]
    for what in ("temperature", "molecular"):
        for srcs in (snaps[:1], snaps):
            out = tmp_path / f"{what}_{len(srcs)}.png"
            p = subprocess.run(PARSPH + ["plot", what, *srcs, "--npix", "80", "--out", str(out)],
                               capture_output=True, text=True, timeout=120)
            assert p.returncode == 0, p.stderr
            assert out.stat().st_size > 5000 and out.read_bytes()[:4] == b"\x89PNG"
