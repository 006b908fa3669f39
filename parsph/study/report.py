"""The outputs of ``parsph study``: study.csv (one row per case and error
measure), study.md (a table per problem) and one Pareto plot per error measure."""
from __future__ import annotations

import csv
import math
import os
import platform
import time
from pathlib import Path

from parsph.study.tables import METRIC_TITLES, METRICS, SCENES


CSV_COLUMNS = ("problem", "knob", "value", "metric", "error", "particles", "steps",
               "us_per_update", "ms_per_particle_run", "wall_s", "failed")


def long_rows(rows: list[dict]) -> list[dict]:
    """One row per case and error measure (the layout of study.csv)."""
    out = []
    for r in rows:
        for m in METRICS[r["problem"]]:
            failed = r.get("failed", "")
            out.append({"problem": r["problem"], "knob": r["knob"], "value": r["value"],
                        "metric": m, "error": r.get(m, math.nan),
                        "particles": r.get("particles", ""), "steps": r.get("steps", ""),
                        "us_per_update": r.get("s_per_update", math.nan) * 1e6,
                        "ms_per_particle_run": r.get("s_per_particle", math.nan) * 1e3,
                        "wall_s": r.get("wall_s", math.nan), "failed": failed})
    return out


def write_outputs(rows: list[dict], out: Path, cmd: str, mode: str, ranks: int,
                  total: float) -> None:
    out.mkdir(parents=True, exist_ok=True)
    flat = long_rows(rows)
    with open(out / "study.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        w.writeheader()
        w.writerows(flat)
    plots = write_plots(flat, out)
    (out / "study.md").write_text(markdown(rows, cmd, mode, ranks, total, plots))


def markdown(rows: list[dict], cmd: str, mode: str, ranks: int, total: float,
             plots: list[Path]) -> str:
    lines = ["# Accuracy study", "", f"Reproduce: `{cmd}`", "",
             f"Mode {mode}; {ranks} rank(s) per case; {total:.0f} s in all on "
             f"{platform.processor() or platform.machine()} ({os.cpu_count()} cores); "
             f"{time.strftime('%Y-%m-%d')}. Costs exclude numba compilation.", ""]
    for problem in dict.fromkeys(r["problem"] for r in rows):
        lines += problem_table(problem, [r for r in rows if r["problem"] == problem]) + [""]
    lines += [f"![{p.stem}]({p.name})" for p in plots]
    return "\n".join(lines) + "\n"


def problem_table(problem: str, rows: list[dict]) -> list[str]:
    metrics = METRICS[problem]
    run_cols = problem != "forces"
    head = ["knob", "value", "N"] + (["steps"] if run_cols else []) + list(metrics) + \
        (["us / particle update", "ms / particle, whole run"] if run_cols
         else ["us / particle, one force evaluation"])
    common = [kv for kv in rows[0]["sets"] if all(kv in r["sets"] for r in rows)]
    lines = [f"## {problem}", "", f"Scene `{SCENES[problem]}` with `{' '.join(common)}`; "
             f"errors: {'; '.join(f'{m}: {METRIC_TITLES[m]}' for m in metrics)}.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "failed" in r:
            lines.append(f"| {r['knob']} | {r['value']} | failed: {r['failed']} |")
            continue
        cells = [r["knob"], r["value"], f"{r['particles']:,}"]
        cells += [str(r["steps"])] if run_cols else []
        cells += [f"{r[m]:.3g}" for m in metrics]
        cells += [f"{r['s_per_update'] * 1e6:.3g}"]
        cells += [f"{r['s_per_particle'] * 1e3:.3g}"] if run_cols else []
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def write_plots(flat: list[dict], out: Path) -> list[Path]:
    """One PNG per (problem, error measure): error against cost, a line per knob."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    groups = dict.fromkeys((r["problem"], r["metric"]) for r in flat)
    for problem, metric in groups:
        rows = [r for r in flat if r["problem"] == problem and r["metric"] == metric
                and not r["failed"] and r["error"] != 0 and math.isfinite(r["error"])]
        if not rows:
            continue
        xs = [("us_per_update", "wall time per particle update [us]")]
        if problem != "forces":
            xs.append(("ms_per_particle_run", "wall time per particle, whole run [ms]"))
        else:
            xs = [("us_per_update", "gravity wall time per particle, one evaluation [us]")]
        fig, axes = plt.subplots(1, len(xs), figsize=(5.5 * len(xs), 4.2), squeeze=False)
        for ax, (col, label) in zip(axes[0], xs):
            _pareto_axis(ax, rows, col, label, METRIC_TITLES[metric])
        fig.suptitle(f"{problem}: {METRIC_TITLES[metric]}")
        fig.tight_layout()
        path = out / f"study_{problem}_{metric}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def _pareto_axis(ax, rows: list[dict], col: str, xlabel: str, ylabel: str) -> None:
    for knob in dict.fromkeys(r["knob"] for r in rows):
        pts = [r for r in rows if r["knob"] == knob]
        x, y = [r[col] for r in pts], [abs(r["error"]) for r in pts]
        ax.plot(x, y, "o-", label=knob)
        for r, xi, yi in zip(pts, x, y):
            ax.annotate(r["value"], (xi, yi), textcoords="offset points", xytext=(4, 3),
                        fontsize=7)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
