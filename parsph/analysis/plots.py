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
