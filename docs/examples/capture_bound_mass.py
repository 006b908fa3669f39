"""The capture encounter (docs/capture.md): the mass still bound to the
protoplanet against time, in Jupiter masses against years, from the run's
snapshots in the scene's own units.

    .venv/bin/python docs/examples/capture_bound_mass.py [OUT]  # OUT: runs/examples/capture

At full size it is the catalogue scene on 2 ranks (about 5 minutes on 2 cores);
PARSPH_EXAMPLE_SIZE=tiny runs 400 unrelaxed particles to t = 0.4 (seconds).
"""
import os
import sys
from pathlib import Path

import matplotlib
import numpy as np

import parsph
from parsph.analysis.encounter import self_bound

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TINY = os.environ.get("PARSPH_EXAMPLE_SIZE") == "tiny"
SMALL = {"initial.n_1": 300, "initial.n_2": 100, "initial.relax": 0,
         "initial.base": "lattice", "run.t_end": 0.4, "run.output_every": 0.1}


def main(out: Path) -> list[tuple[float, float]]:
    scene = parsph.Scene("capture", SMALL if TINY else None)
    folder = parsph.run(scene, ranks=1 if TINY else 2, out=out, overwrite=True, quiet=TINY)
    n_1 = scene["initial.n_1"]  # particles 0 .. n_1 - 1 are the star
    rows = []
    for snap in folder:
        planet = snap["ParticleIDs"].v >= n_1
        mass = snap["Masses"][planet]
        bound = self_bound(snap["Coordinates"][planet].v, snap["Velocities"][planet].v,
                           mass.v, snap["SmoothingLength"][planet].v, G=scene["gravity.G"])
        t, m = snap.time.to("yr"), mass[bound].sum().to("Mjup")
        rows.append((float(t.v), float(m.v)))
        print(f"t = {t:8.4f}   bound to the protoplanet: {m:.4f}")
    t, m = np.array(rows).T
    fig, ax = plt.subplots(figsize=(5, 3.8))
    ax.plot(t, m, "o-")
    ax.set_xlabel("t [yr]")
    ax.set_ylabel("mass bound to the protoplanet [$M_J$]")
    ax.set_title(f"capture: {scene['initial.n_1']} + {scene['initial.n_2']} particles")
    fig.tight_layout()
    fig.savefig(out / "bound_mass.png", dpi=100)
    plt.close(fig)
    return rows


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/examples/capture"))
