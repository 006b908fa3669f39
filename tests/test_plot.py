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


def test_panels_share_window_and_scale():
    from parsph.analysis.plots import _image

    g = (np.arange(12) + 0.5) / 12 - 0.5
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    d = {"Coordinates": pos, "Masses": np.full(pos.shape[0], 1 / pos.shape[0]),
         "SmoothingLength": np.full(pos.shape[0], 1.3 / 12), "dim": 3}
    img, ext, kind, _ = _image(d, "column", 2, 0.0, 64, (-0.3, 0.3, -0.3, 0.3))
    assert kind == "column" and ext[0] == -0.3 and img.shape == (64, 64)
