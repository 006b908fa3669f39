"""A parameter scan of the viscosity's alpha on the Sedov-Taylor blast: the
shock radius against the similarity solution and the energy error of each run
(diagnostics.csv), against alpha.

    .venv/bin/python docs/examples/sedov_alpha_scan.py [OUT]    # OUT: runs/examples/sedov

At full size each run is the catalogue scene on 2 ranks (36 s on 2 cores);
PARSPH_EXAMPLE_SIZE=tiny runs 12^3 particles to t = 0.01 on one (seconds).
"""
import os
import sys
from pathlib import Path

import matplotlib
import numpy as np

import parsph
from parsph.analysis.errors import sedov_radius_error

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TINY = os.environ.get("PARSPH_EXAMPLE_SIZE") == "tiny"
ALPHAS = [0.5, 2.0] if TINY else [0.25, 0.5, 1.0, 1.5, 2.0]
SIZE = {"initial.n": 12, "run.t_end": 0.01} if TINY else {}


def main(out: Path) -> list[tuple[float, float, float]]:
    rows = []
    for alpha in ALPHAS:
        scene = parsph.Scene("sedov", {**SIZE, "viscosity.alpha": alpha,
                                       "run.output_every": 0.0})
        folder = parsph.run(scene, ranks=1 if TINY else 2, out=out / f"alpha{alpha:g}",
                            overwrite=True, quiet=True)
        snap = folder[-1]
        radius = sedov_radius_error(snap["Coordinates"].v, snap["Velocities"].v,
                                    snap["Masses"].v, snap.time.v, scene["initial.energy"],
                                    scene["initial.rho"], scene["eos.gamma"])
        e_tot = folder.diagnostics["E_tot"].v
        drift = abs(e_tot[-1] / e_tot[0] - 1.0)
        rows.append((alpha, radius, drift))
        print(f"alpha = {alpha:4.2f}   shock radius error {radius:+.4f}   |dE/E| {drift:.2e}")
    alpha, radius, drift = np.array(rows).T
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
    a.plot(alpha, 100 * radius, "o-")
    a.set_ylabel("shock radius - exact [%]")
    b.semilogy(alpha, drift, "o-")
    b.set_ylabel("|E_tot(t_end) / E_tot(0) - 1|")
    for ax in (a, b):
        ax.set_xlabel("viscosity alpha (beta = 2)")
    fig.suptitle(f"Sedov blast, {scene['initial.n']}$^3$ particles, t = {snap.time.v:g}")
    fig.tight_layout()
    fig.savefig(out / "sedov_alpha.png", dpi=100)
    plt.close(fig)
    return rows


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/examples/sedov"))
