"""Figures from run folders (PNG, matplotlib without a display)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from parsph.analysis import images
from parsph.api.snapshot import Snapshot
from parsph.errors import ParsphError


def plot_energies(run_dir: str | Path, out: str | Path, title: str | None = None) -> Path:
    """Kinetic, thermal, potential and total energy against time (in yr and erg
    for a scene in physical units); the total with the time-integrated Omega
    too when the run has gravity; the radiated energy and the total with it when
    it has radiation."""
    from parsph.api.folder import RunFolder

    folder = RunFolder(run_dir)
    series = folder.diagnostics
    physical = folder.units.physical
    t_unit, e_unit = ("yr", "erg") if physical else ("code time", "code units")

    def col(name: str) -> np.ndarray:
        q = series[name]
        return (q.to("yr" if name == "t" else "erg") if physical else q).v

    plt = images.figure()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    t = col("t")
    ax.plot(t, col("E_kin"), label="kinetic")
    ax.plot(t, col("E_therm"), label="thermal")
    if "E_pot" in series.columns:
        ax.plot(t, col("E_pot"), label="potential $\\Omega$")
        ax.plot(t, col("E_tot_int"), ":", color="k", label="total with integrated $\\Omega$")
    e_tot = col("E_tot")
    ax.plot(t, e_tot, "k-", label="total")
    what = "E"
    if "E_rad" in series.columns:  # radiation: the conserved total includes what left
        ax.plot(t, col("E_rad"), label="radiated")
        e_tot, what = col("E_tot_rad"), "(E + E_rad)"
        ax.plot(t, e_tot, "--", color="0.4", label="total + radiated")
    drift = np.max(np.abs(e_tot - e_tot[0])) / max(abs(e_tot[0]), 1e-300)
    ax.set_xlabel(f"t [{t_unit}]")
    ax.set_ylabel(f"energy [{e_unit}]")
    ax.set_title(title or f"{Path(run_dir).name}: max |d{what}/{what}| = {drift:.2e}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, plt, out)


def _arrays(snap: Snapshot) -> dict:
    """Every field of a snapshot in code units, with its time, dimension and scene."""
    d = {k: snap[k].v for k in snap.fields}
    d.update(Time=float(snap.time.v), dim=snap.dim, scene=snap.source or {})
    return d


def plot_image(snap: str | Path, out: str | Path, kind: str = "column", axis: int = 2,
               at: float = 0.0, npix: int = 400, extent=None, clim=None) -> Path:
    """One image of a snapshot: column density, a density slice (log colour
    scale), the gas's mass-weighted temperature or molecular fraction, or any
    field's mass-weighted mean along the line of sight."""
    return plot_panels([snap], out, kind, axis, at, npix, extent, clim)


def plot_panels(snaps, out: str | Path, kind: str = "column", axis: int = 2, at: float = 0.0,
                npix: int = 300, extent=None, clim=None) -> Path:
    """One image (kinds as plot_image) per snapshot, side by side, on one
    window (``extent``, or the union of the snapshots' extents) and one colour
    scale (``clim``, or the range of all panels), so that the panels compare."""
    data = [Snapshot(s) for s in snaps]
    extent = images.window(data, axis, extent)
    pics = [images.picture(d, kind, axis, at, npix, extent) for d in data]
    shown, vmin, vmax, cmap = images.colour_scale(pics, clim)
    plt = images.figure()
    k = len(pics)
    # constrained: labels with units are long, and must not run into the next panel
    fig, axes = plt.subplots(1, k, figsize=(3.2 * k + 1.6, 3.8), squeeze=False,
                             layout="constrained")
    for j, (ax, d, img, pic) in enumerate(zip(axes[0], data, shown, pics)):
        im = images.draw(ax, img, pic.extent, vmin, vmax, cmap)
        images.label_axes(ax, d, pic.axis)
        if j:
            ax.set_ylabel("")  # the row shares the first panel's
        ax.set_title(images.time_label(d))
    fig.colorbar(im, ax=list(axes[0]), label=pics[0].label, shrink=0.9)
    name = (data[0].source or {}).get("run", {}).get("name", "")
    if k == 1:
        axes[0][0].set_title(f"{name}  {images.time_label(data[0])}")
    else:
        fig.suptitle(name)
    return _save(fig, plt, out)


def plot_profile(snap: str | Path, out: str | Path) -> Path:
    """Particle profiles against the scene's exact solution where it has one
    (shock tube: Riemann; Sedov: similarity solution; polytrope: Lane-Emden;
    Evrard: the initial 1/r profile for reference)."""
    snap = Snapshot(snap)
    d = _arrays(snap)
    scene, t = d["scene"], d["Time"]
    kind = scene.get("initial", {}).get("kind", "")
    x = d["Coordinates"]
    plt = images.figure()
    if kind == "shock_tube":
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        _tube(axes, d, scene, t)
        for ax, dims, name in zip(axes, PROFILE_DIMS, ("density", "velocity", "pressure")):
            _in_units(ax, snap, dims, name, "x")
    else:
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        com = (d["Masses"][:, None] * x).sum(0) / d["Masses"].sum()
        r = np.linalg.norm(x - (com if kind != "sedov" else 0.0), axis=1)
        ax.plot(r, d.get("Density", np.zeros_like(r)), ".", ms=1.5, label="particles")
        _radial_reference(ax, kind, scene, t, r)
        _in_units(ax, snap, PROFILE_DIMS[0], "density", "r")
        ax.set_yscale("log" if kind in ("evrard", "polytrope") else "linear")
        if kind in ("evrard",):
            ax.set_xscale("log")
        ax.legend(fontsize=8)
        ax.set_title(f"{scene.get('run', {}).get('name', '')}  {images.time_label(snap)}")
    fig.tight_layout()
    return _save(fig, plt, out)


#: (length, mass, time) exponents of the profiles' density, velocity and pressure
PROFILE_DIMS = ((-3, 1, 0), (1, 0, -1), (-1, 1, -2))


def _in_units(ax, snap: Snapshot, dims: tuple[int, int, int], name: str, x: str) -> None:
    """A profile's axes labelled in the scene's units: its curves (particles and the
    exact solution, drawn in code units) scaled to cgs where the scene is physical."""
    factor = snap.units.cgs_factor(dims)
    for line in ax.lines:
        line.set_ydata(np.asarray(line.get_ydata()) * factor)
    ax.relim()
    ax.autoscale_view()
    ax.set_xlabel(f"{x} [{images.length_label(snap)}]")
    ax.set_ylabel(f"{name} [{images.unit_label(dims, snap)}]")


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
    kinds = fig.canvas.get_supported_filetypes()
    if out.suffix.lstrip(".").lower() not in kinds:
        plt.close(fig)
        raise ParsphError(f"cannot write '{out}': a figure is one of "
                          f"{', '.join('.' + k for k in sorted(kinds))}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=100)
    except OSError as exc:
        raise ParsphError(f"cannot write '{out}': {exc.strerror or exc}") from None
    finally:
        plt.close(fig)
    return out


def plot_h2_he_eos(out_dir: str | Path, X: float = 0.7, Y: float = 0.28,
                   T_diss: float = 2000.0) -> list[Path]:
    """The hydrogen-helium EOS: c_v(T), T(u) and mu(u) as eos_cv.png,
    eos_T_of_u.png and eos_mu_of_u.png in ``out_dir``."""
    from parsph.physics import h2_he
    from parsph.units import EV, K_B, M_H

    plt = images.figure()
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
