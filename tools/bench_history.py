"""The history of `parsph bench` figures: one line per run in docs/bench/history.jsonl,
with the machine score measured in the run's own process, and the trend.

    .venv/bin/parsph bench hydro_box --json /tmp/box.json
    .venv/bin/python tools/bench_history.py add /tmp/box.json     # append to the history
    .venv/bin/python tools/bench_history.py show --plot docs/images/bench_trend.png

`parsph bench CASE --history docs/bench/history.jsonl` appends in one go; the
lines are made by parsph.bench.history.
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

from parsph.bench.history import append, label, read, record  # noqa: F401  (record: tests use it)
from parsph.errors import ParsphError

HISTORY = Path(__file__).resolve().parents[1] / "docs" / "bench" / "history.jsonl"


def show(rows: list[dict], plot: str | None) -> None:
    """The history as a table, and (with ``plot``) updates/s per unit score against date."""
    width = max([11] + [len(label(r)) + 1 for r in rows])
    print(f"{'date':<17}{'commit':<10}{'case':<{width}}{'N':>9}{'ranks':>6}{'updates/s':>12}"
          f"{'score':>7}{'per score':>12}")
    for r in rows:
        print(f"{r['date']:<17}{r['commit']:<10}{label(r):<{width}}{r['particles']:>9}"
              f"{r['ranks']:>6}{r['updates_per_second']:>12,}{r['machine_score']:>7.2f}"
              f"{r['updates_per_second_per_score']:>12,}")
    if plot and rows:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        for key in sorted({(label(r), r["particles"], r["ranks"]) for r in rows}):
            mine = [r for r in rows if (label(r), r["particles"], r["ranks"]) == key]
            dates = [datetime.datetime.strptime(r["date"], "%Y-%m-%d %H:%M") for r in mine]
            ax.plot(dates, [r["updates_per_second_per_score"] for r in mine], "o-",
                    label=f"{key[0]} {key[1]:,}, {key[2]} rank(s)")
        ax.set_ylabel("particle updates/s per unit machine score")
        ax.set_yscale("log")
        ax.legend(fontsize=8)
        fig.autofmt_xdate()
        fig.tight_layout()
        fig.savefig(plot, dpi=110)
        print(f"wrote {plot}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    add = sub.add_parser("add", help="append `parsph bench --json` results to the history")
    add.add_argument("results", nargs="+")
    view = sub.add_parser("show", help="print the history (and plot its trend)")
    view.add_argument("--plot", help="write the trend to this PNG")
    args = ap.parse_args()
    try:
        if args.command == "add":
            n = append(HISTORY, [json.loads(Path(p).read_text()) for p in args.results])
            print(f"{n} record(s) added to {HISTORY}")
        else:
            show(read(HISTORY), args.plot)
    except (ParsphError, OSError, json.JSONDecodeError) as e:
        sys.exit(f"bench_history: {e}")


if __name__ == "__main__":
    main()
