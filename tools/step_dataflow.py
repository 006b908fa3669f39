"""Draw one step's data flow for docs/architecture.md from a scene's assembled
pipeline (what ``parsph info`` prints): the rooms a step passes through, the
stages of each effect with the fields they write, and what travels between
ranks. Nothing in the picture is typed by hand but the room names.

    .venv/bin/python tools/step_dataflow.py [SCENE] [--out docs/images/step_dataflow.png]
"""
from __future__ import annotations

import argparse
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyBboxPatch  # noqa: E402

#: fill colour of each room
ROOM_COLOUR = {"integrate": "#fde0c5", "engine": "#d7e8f7", "parallel": "#f6d0d8",
               "physics": "#d8f0d2", "io": "#ece0f5"}


def step_boxes(sim) -> list[tuple[str, str, str]]:
    """(room, title, detail) of each box, top to bottom, for one global step."""
    p = sim.pipeline()
    exchanged = {text.split(":")[0]: text.split(":", 1)[1].strip() for text in p["exchanged"]}
    boxes = [("integrate", f"integrator {p['integrator']}", "kick, drift, predict v and u"),
             ("engine", "engine.order", "key cube, (key, id) sort, domains, forest")]
    for stage, effect, writes in p["stages"]:
        if stage == "smoothing" and "smoothing ghosts" in exchanged:
            boxes.append(("parallel", "engine.workstore: enter (radius of the k-th neighbour)",
                          "ghosts bring " + exchanged["smoothing ghosts"]))
        if stage == "neighbours" and "density ghosts" in exchanged:
            boxes.append(("parallel", "engine.workstore: enter (kernel support)",
                          "ghosts bring " + exchanged["density ghosts"]))
        if stage == "force" and "refresh" in exchanged:
            boxes.append(("parallel", "engine.workstore: refresh",
                          "ghosts get " + exchanged["refresh"]))
        if stage == "gravity" and "gravity" in exchanged:
            boxes.append(("parallel", "parallel.essential", exchanged["gravity"]))
        detail = f"{stage} stage" + (f": writes {', '.join(writes)}" if writes else "")
        boxes.append(("physics", effect, detail))
    boxes += [("engine", "engine.evaluate", "time-step criteria of every effect"),
              ("integrate", "closing kick", "v, u at the new time"),
              ("io", "io.output", "diagnostics row, snapshot or checkpoint when due")]
    return boxes


def draw(boxes: list[tuple[str, str, str]], title: str, out: str) -> None:
    height = 0.62
    fig, ax = plt.subplots(figsize=(7.5, 0.75 * len(boxes) + 0.8))
    for k, (room, name, detail) in enumerate(boxes):
        y = -k
        ax.add_patch(FancyBboxPatch((0.0, y - height / 2), 10.0, height,
                                    boxstyle="round,pad=0.02,rounding_size=0.12",
                                    fc=ROOM_COLOUR[room], ec="0.35", lw=0.8))
        ax.text(0.25, y + 0.08, name, fontsize=9.5, weight="bold", va="center")
        ax.text(0.25, y - 0.16, detail, fontsize=8, va="center", color="0.2")
        ax.text(9.8, y, room, fontsize=8, va="center", ha="right", style="italic", color="0.3")
        if k:
            ax.annotate("", xy=(5.0, y + height / 2), xytext=(5.0, y + 1 - height / 2),
                        arrowprops={"arrowstyle": "-|>", "color": "0.35", "lw": 0.8})
    ax.set_xlim(-0.2, 10.2)
    ax.set_ylim(-len(boxes) + 0.4, 0.8)
    ax.axis("off")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default="evrard")
    ap.add_argument("--out", default="docs/images/step_dataflow.png")
    args = ap.parse_args()
    from parsph.engine import Simulation
    from parsph.parallel.domain import self_comm
    from parsph.scene import load_scene

    scene = load_scene(args.scene, ["initial.n=500"] if args.scene == "evrard" else [])
    with tempfile.TemporaryDirectory() as tmp:
        sim = Simulation(scene, comm=self_comm(), out_dir=tmp, quiet=True)
        draw(step_boxes(sim), f"one step of '{args.scene}' (several ranks)", args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
