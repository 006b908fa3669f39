"""Figures from run folders (PNG, matplotlib without a display)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def read_diagnostics(run_dir: str | Path) -> np.ndarray:
    from parsph.errors import ParsphError

    path = Path(run_dir) / "diagnostics.csv"
    if not path.is_file():
        raise ParsphError(f"no diagnostics.csv in '{run_dir}': is it a parsph run folder?")
    return np.genfromtxt(path, delimiter=",", names=True)


def plot_energies(run_dir: str | Path, out: str | Path, title: str | None = None) -> Path:
    """Kinetic, thermal, potential and total energy against time; the total
    with the time-integrated Omega too when the run has gravity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = read_diagnostics(run_dir)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(d["t"], d["E_kin"], label="kinetic")
    ax.plot(d["t"], d["E_therm"], label="thermal")
    if "E_pot" in d.dtype.names:
        ax.plot(d["t"], d["E_pot"], label="potential $\\Omega$")
        ax.plot(d["t"], d["E_tot_int"], ":", color="k", label="total with integrated $\\Omega$")
    ax.plot(d["t"], d["E_tot"], "k-", label="total")
    drift = np.max(np.abs(d["E_tot"] - d["E_tot"][0])) / max(abs(d["E_tot"][0]), 1e-300)
    ax.set_xlabel("t")
    ax.set_ylabel("energy")
    ax.set_title(title or f"{Path(run_dir).name}: max |dE/E| = {drift:.2e}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def _snapshot(path: str | Path):
    import json

    import h5py

    from parsph.errors import ParsphError

    try:
        with h5py.File(path, "r") as f:
            g = f["PartType0"]
            d = {k: g[k][...] for k in g}
            d["Time"] = float(f["Header"].attrs["Time"])
            d["dim"] = int(f["Header"].attrs.get("Dimension", 3))
            d["scene"] = json.loads(f["Parameters"].attrs["scene_json"])
    except (OSError, KeyError) as exc:
        raise ParsphError(f"'{path}' is not a readable parsph snapshot ({exc})") from None
    return d


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: the kinds of image: what render draws, and the gas quantity it averages (None: density)
IMAGE_KINDS = {"column": ("column", None), "slice": ("slice", None),
               "temperature": ("column", "temperature"), "molecular": ("column", "molecular")}


def _image(d: dict, kind: str, axis: int, at: float, npix: int, extent):
    from parsph.analysis.render import render
    from parsph.errors import ParsphError

    if "SmoothingLength" not in d:
        raise ParsphError("the snapshot has no SmoothingLength: nothing to interpolate with")
    if d["dim"] == 1:
        raise ParsphError("a 1D snapshot has no image; use 'parsph plot profile'")
    mode, quantity = IMAGE_KINDS[kind]
    values = None
    if quantity is not None:
        from parsph.analysis.gas import gas_state

        if "InternalEnergy" not in d or "Density" not in d:
            raise ParsphError(f"'parsph plot {kind}' needs Density and InternalEnergy in the "
                              "snapshot")
        values = gas_state(d["Density"], d["InternalEnergy"], d["scene"],
                           d.get("ParticleIDs"))[quantity]
    if d["dim"] == 2:
        mode, axis = "map2d", 2
    img, ext = render(d["Coordinates"], d["Masses"], d["SmoothingLength"], mode, axis, at, npix,
                      extent=None if extent is None else tuple(extent), values=values)
    return img, ext, kind if quantity is not None or d["dim"] == 3 else "map2d", axis


def _image_labels(ax, kind: str, axis: int, at: float) -> str:
    names = "xyz"
    a, b = [names[k] for k in range(3) if k != axis]
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    return {"column": "log10 column density", "slice": f"log10 density at {names[axis]} = {at:g}",
            "map2d": "log10 density",
            "temperature": "log10 T [K] (mass-weighted)",
            "molecular": "log10 fraction of H in H$_2$ (mass-weighted)"}[kind]


#: the molecular fraction's colour scale: 1e-4 .. 1 (less shows as 1e-4; no gas stays grey)
MOLECULAR_DECADES_SHOWN = -4.0


def _colour_scale(kind: str, images: list[np.ndarray]) -> tuple[list[np.ndarray], float, float,
                                                                 str]:
    """The images as drawn (log10), their shared limits and colour map. Density
    scales span at most six decades: isolated particles (huge h, tiny column)
    would stretch them."""
    if kind == "molecular":  # four decades: a rim of molecular gas shows against none
        floor = 10.0 ** MOLECULAR_DECADES_SHOWN
        return [np.log10(np.clip(img, floor, None)) for img in images], \
            MOLECULAR_DECADES_SHOWN, 0.0, "viridis"
    if kind == "temperature":
        shown = [np.log10(img) for img in images]
        values = np.concatenate([x[np.isfinite(x)] for x in shown] or [np.zeros(1)])
        values = values if values.size else np.zeros(1)
        return shown, float(values.min()), float(values.max()), "magma"
    values = np.concatenate([img[img > 0] for img in images] or [np.ones(1)])
    values = values if values.size else np.ones(1)
    vmax = float(values.max())
    vmin = max(float(np.percentile(values, 1)), vmax * 1e-6)
    return [np.log10(np.clip(img, vmin, None)) for img in images], np.log10(vmin), \
        np.log10(vmax), "inferno"


def _draw(ax, shown: np.ndarray, ext, vmin: float, vmax: float, cmap: str):
    import matplotlib

    colours = matplotlib.colormaps[cmap].with_extremes(bad="0.2")  # no gas: dark grey
    return ax.imshow(shown, origin="lower", extent=ext, cmap=colours, vmin=vmin, vmax=vmax)


def plot_image(snap: str | Path, out: str | Path, kind: str = "column", axis: int = 2,
               at: float = 0.0, npix: int = 400, extent=None) -> Path:
    """One image of a snapshot: column density, a density slice (log colour
    scale), or the gas's mass-weighted temperature or molecular fraction."""
    return plot_panels([snap], out, kind, axis, at, npix, extent)


def plot_panels(snaps, out: str | Path, kind: str = "column", axis: int = 2, at: float = 0.0,
                npix: int = 300, extent=None) -> Path:
    """One image (kinds as plot_image) per snapshot, side by side, on one
    window (``extent``, or the union of the snapshots' extents) and one colour
    scale, so that the panels compare."""
    data = [_snapshot(s) for s in snaps]
    if extent is None:
        from parsph.analysis.render import default_extent

        look = 2 if data[0]["dim"] == 2 else axis
        boxes = np.array([default_extent(d["Coordinates"], look) for d in data])
        extent = (boxes[:, 0].min(), boxes[:, 1].max(), boxes[:, 2].min(), boxes[:, 3].max())
    images = [_image(d, kind, axis, at, npix, extent) for d in data]
    shown, vmin, vmax, cmap = _colour_scale(images[0][2], [im[0] for im in images])
    plt = _figure()
    k = len(images)
    fig, axes = plt.subplots(1, k, figsize=(3.2 * k + 1.6, 3.6), squeeze=False)
    for ax, d, img, (_, ext, kd, ax_k) in zip(axes[0], data, shown, images):
        im = _draw(ax, img, ext, vmin, vmax, cmap)
        label = _image_labels(ax, kd, ax_k, at)
        ax.set_title(f"t = {d['Time']:.4g}")
    fig.colorbar(im, ax=list(axes[0]), label=label, shrink=0.9)
    name = data[0]["scene"].get("run", {}).get("name", "")
    if k == 1:
        axes[0][0].set_title(f"{name}  t = {data[0]['Time']:.4g}")
    else:
        fig.suptitle(name)
    return _save(fig, plt, out)


def plot_profile(snap: str | Path, out: str | Path) -> Path:
    """Particle profiles against the scene's exact solution where it has one
    (shock tube: Riemann; Sedov: similarity solution; polytrope: Lane-Emden;
    Evrard: the initial 1/r profile for reference)."""
    d = _snapshot(snap)
    scene, t = d["scene"], d["Time"]
    kind = scene.get("initial", {}).get("kind", "")
    x = d["Coordinates"]
    plt = _figure()
    if kind == "shock_tube":
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        _tube(axes, d, scene, t)
    else:
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        com = (d["Masses"][:, None] * x).sum(0) / d["Masses"].sum()
        r = np.linalg.norm(x - (com if kind != "sedov" else 0.0), axis=1)
        ax.plot(r, d.get("Density", np.zeros_like(r)), ".", ms=1.5, label="particles")
        _radial_reference(ax, kind, scene, t, r)
        ax.set_xlabel("r")
        ax.set_ylabel("density")
        ax.set_yscale("log" if kind in ("evrard", "polytrope") else "linear")
        if kind in ("evrard",):
            ax.set_xscale("log")
        ax.legend(fontsize=8)
        ax.set_title(f"{scene.get('run', {}).get('name', '')}  t = {t:.4g}")
    fig.tight_layout()
    return _save(fig, plt, out)


def _tube(axes, d, scene, t):
    from parsph.analysis.riemann import RiemannProblem, State

    ini, gamma = scene.get("initial", {}), scene.get("eos", {}).get("gamma", 5.0 / 3.0)
    left = State(ini.get("rho_left", 1.0), ini.get("v_left", 0.0), ini.get("p_left", 1.0))
    right = State(ini.get("rho_right", 0.125), ini.get("v_right", 0.0), ini.get("p_right", 0.1))
    x = d["Coordinates"][:, 0]
    xx = np.linspace(x.min(), x.max(), 2000)
    exact = RiemannProblem(left, right, gamma).sample(xx, t) if t > 0 else None
    for ax, (name, q, k) in zip(axes, (("density", d["Density"], 0),
                                       ("velocity", d["Velocities"][:, 0], 1),
                                       ("pressure", d["Pressure"], 2))):
        ax.plot(x, q, ".", ms=2, label="particles")
        if exact is not None:
            ax.plot(xx, exact[k], "k-", lw=0.8, label="exact")
        ax.set_xlabel("x")
        ax.set_ylabel(name)
    axes[0].legend(fontsize=8)
    axes[1].set_title(f"{scene.get('run', {}).get('name', '')}  t = {t:.4g}")


def _radial_reference(ax, kind, scene, t, r):
    ini = scene.get("initial", {})
    rr = np.linspace(max(r.min(), 1e-3), r.max(), 800)
    if kind == "sedov" and t > 0:
        from parsph.analysis.sedov import sedov_profile

        dim = scene.get("domain", {}).get("dim", 3)
        rho, _, _ = sedov_profile(rr, t, ini.get("energy", 1.0), ini.get("rho", 1.0),
                                  scene.get("eos", {}).get("gamma", 5.0 / 3.0), dim)
        ax.plot(rr, rho, "k-", lw=0.8, label="Sedov-Taylor")
    elif kind == "polytrope":
        from parsph.analysis.lane_emden import solve

        le = solve(ini.get("index", 1.5))
        alpha, rho_c, _ = le.scaled(ini.get("mass", 1.0), ini.get("radius", 1.0),
                                    scene.get("gravity", {}).get("G", 1.0))
        rr = rr[rr < alpha * le.xi1]
        ax.plot(rr, rho_c * np.interp(rr / alpha, le.xi, le.theta) ** le.n, "k-", lw=0.8,
                label="Lane-Emden")
    elif kind == "evrard":
        M, R = ini.get("mass", 1.0), ini.get("radius", 1.0)
        rr = rr[rr < R]
        ax.plot(rr, M / (2 * np.pi * R * R * rr), "k--", lw=0.8, label="initial M/(2 pi R^2 r)")


def _save(fig, plt, out) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_h2_he_eos(out_dir: str | Path, X: float = 0.7, Y: float = 0.28,
                   T_diss: float = 2000.0) -> list[Path]:
    """The hydrogen-helium EOS: c_v(T), T(u) and mu(u) as eos_cv.png,
    eos_T_of_u.png and eos_mu_of_u.png in ``out_dir``."""
    from parsph.physics import h2_he
    from parsph.units import EV, K_B, M_H

    plt = _figure()
    out_dir = Path(out_dir)
    tab = h2_he.h2_he_table(X, Y, T_diss)
    T = np.logspace(0.0, np.log10(T_diss), 400)
    per_gram = K_B / M_H
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.semilogx(T, h2_he.cv_h2(T), label="H$_2$ per molecule (3:1 ortho:para)")
    ax.semilogx(T, h2_he.cv_molecular(T, X, Y) / per_gram, label=f"mix, $c_v m_H / k$ per gram (X={X}, Y={Y})")
    Ta = np.logspace(np.log10(T_diss), 5.0, 50)
    ax.semilogx(Ta, np.full(Ta.size, h2_he.cv_atomic(X, Y) / per_gram), "C1")
    ax.axvline(T_diss, color="k", ls=":", lw=0.8)
    ax.text(T_diss * 1.1, 2.6, f"4.48 eV per H$_2$\nabsorbed at {T_diss:g} K", fontsize=8)
    ax.set_xlabel("T [K]")
    ax.set_ylabel("$c_v / k$")
    ax.set_title("Specific heat at constant volume")
    ax.legend(fontsize=8, loc="upper left")
    paths = [_save(fig, plt, out_dir / "eos_cv.png")]
    for name, y, label in (("eos_T_of_u.png", tab.T, "T [K]"), ("eos_mu_of_u.png", tab.mu, "$\\mu$")):
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        ax.loglog(tab.u[1:], y[1:]) if name == "eos_T_of_u.png" else ax.semilogx(tab.u[1:], y[1:])
        plateau = tab.u[tab.T == T_diss]
        ax.axvspan(plateau[0], plateau[-1], color="0.9",
                   label=f"dissociation: {h2_he.latent_heat(X) / (0.5 * X / M_H) / EV:.2f} eV "
                         "per H$_2$")
        ax.set_xlabel("u [erg / g]")
        ax.set_ylabel(label)
        ax.set_title(f"Lookup table: {label.split(' ')[0]}(u), X={X}, Y={Y}, T_diss={T_diss:g} K")
        ax.legend(fontsize=8)
        paths.append(_save(fig, plt, out_dir / name))
    return paths
