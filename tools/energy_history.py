"""Plot |E_tot / E_tot(0) - 1| against time for run folders (their diagnostics.csv).

    .venv/bin/python tools/energy_history.py --out docs/images/gradh_energy.png \
        "Evrard 10^4, thesis=runs/evrard_thesis" "Evrard 10^4, grad-h=runs/evrard_gradh" ...

Each argument is LABEL=FOLDER; a label that ends in "(int)" plots E_tot_int (the
thesis's bookkeeping with the time-integrated potential) instead of E_tot.
Panels are grouped by the label's text before the comma.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def drift(folder: Path, column: str) -> tuple[np.ndarray, np.ndarray]:
    d = np.genfromtxt(folder / "diagnostics.csv", delimiter=",", names=True)
    return d["t"], np.abs(d[column] / d[column][0] - 1.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", metavar="LABEL=FOLDER")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    panels: dict[str, list[tuple[str, Path]]] = {}
    for item in args.runs:
        label, _, folder = item.rpartition("=")
        panels.setdefault(label.split(",")[0], []).append((label, Path(folder)))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
    for ax, (title, runs) in zip(axes[0], panels.items()):
        for label, folder in runs:
            column = "E_tot_int" if label.endswith("(int)") else "E_tot"
            t, e = drift(folder, column)
            ax.semilogy(t[1:], np.maximum(e[1:], 1e-9), label=label.split(",", 1)[-1].strip())
        ax.set_title(title)
        ax.set_xlabel("t")
        ax.set_ylabel("|E / E(0) - 1|")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
