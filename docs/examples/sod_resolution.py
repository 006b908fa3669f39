"""Resolution study of the Sod shock tube: the L1 error of the density against
the exact Riemann solution at t_end, for several particle numbers, and a plot
of L1 against N with the fitted order.

    .venv/bin/python docs/examples/sod_resolution.py [OUT]    # OUT: runs/examples/sod

PARSPH_EXAMPLE_SIZE=tiny runs it at the size of the tests (seconds).
"""
import os
import sys
from pathlib import Path

import matplotlib
import numpy as np

import parsph
from parsph.analysis.errors import sod_l1

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402

TINY = os.environ.get("PARSPH_EXAMPLE_SIZE") == "tiny"
LEFT = [32, 64] if TINY else [128, 256, 512, 1024]  # particles left of the membrane
T_END = 0.05 if TINY else 0.2


def main(out: Path) -> list[tuple[int, float]]:
    rows = []
    for n_left in LEFT:
        scene = parsph.Scene("sod", {"initial.n_left": n_left, "run.t_end": T_END,
                                     "run.output_every": 0.0})
        folder = parsph.run(scene, out=out / f"n{n_left}", overwrite=True, quiet=True)
        snap = folder[-1]  # the last snapshot: t = t_end
        x = snap["Coordinates"][:, 0].v
        l1, _ = sod_l1(x, snap["Density"].v, snap["Velocities"][:, 0].v, snap.time.v,
                       gamma=scene["eos.gamma"])
        rows.append((snap.n, l1))
        print(f"N = {snap.n:5d}   L1(rho) = {l1:.4e}")
    n, l1 = np.array(rows).T
    order = np.polyfit(np.log(n), np.log(l1), 1)[0]
    print(f"L1 ~ N^{order:.2f}")
    fig, ax = plt.subplots(figsize=(5, 3.8))
    ax.loglog(n, l1, "o-", label=f"parsph, L1 ~ N$^{{{order:.2f}}}$")
    ax.set_xlabel("particles N")
    ax.set_ylabel("L1 error of the density")
    ax.set_title(f"Sod shock tube at t = {T_END}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "sod_l1.png", dpi=100)
    plt.close(fig)
    return rows


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/examples/sod"))
