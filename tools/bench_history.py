"""The history of `parsph bench` figures: one line per run in docs/bench/history.jsonl,
with the machine score measured in the run's own process, and the trend.

    .venv/bin/parsph bench hydro_box --json /tmp/box.json
    .venv/bin/python tools/bench_history.py add /tmp/box.json     # append to the history
    .venv/bin/python tools/bench_history.py show --plot docs/images/bench_trend.png

A record keeps the date, the commit, the case, the particles and ranks, the
updates per second, the machine score and their ratio: the ratio is the
figure to compare across days, the raw rate moves with the machine.
"""
from __future__ import annotations

import argparse
import datetime
import json
import subprocess
from pathlib import Path

HISTORY = Path(__file__).resolve().parents[1] / "docs" / "bench" / "history.jsonl"


def record(result: dict) -> dict:
    """The history line of one `parsph bench CASE --json` result."""
    if "machine_score" not in result or "updates_per_second" not in result:
        raise SystemExit("bench_history: not a `parsph bench CASE` result with a machine score "
                         "(the block and snapshot benches are not kept here)")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=HISTORY.parent).stdout.strip()
    return {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
            "commit": commit or "unknown", "case": result["case"],
            "particles": result["particles"], "ranks": result["ranks"],
            "updates_per_second": round(result["updates_per_second"]),
            "machine_score": round(result["machine_score"]["score"], 3),
            "updates_per_second_per_score": round(result["updates_per_second_per_score"])}


def read(path: Path = HISTORY) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def show(rows: list[dict], plot: str | None) -> None:
    """The history as a table, and (with ``plot``) updates/s per unit score against date."""
    print(f"{'date':<17}{'commit':<10}{'case':<11}{'N':>9}{'ranks':>6}{'updates/s':>12}"
          f"{'score':>7}{'per score':>12}")
    for r in rows:
        print(f"{r['date']:<17}{r['commit']:<10}{r['case']:<11}{r['particles']:>9}{r['ranks']:>6}"
              f"{r['updates_per_second']:>12,}{r['machine_score']:>7.2f}"
              f"{r['updates_per_second_per_score']:>12,}")
    if plot and rows:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        for key in sorted({(r["case"], r["particles"], r["ranks"]) for r in rows}):
            mine = [r for r in rows if (r["case"], r["particles"], r["ranks"]) == key]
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
    if args.command == "add":
        lines = [record(json.loads(Path(p).read_text())) for p in args.results]
        with HISTORY.open("a") as f:
            for line in lines:
                f.write(json.dumps(line) + "\n")
        print(f"{len(lines)} record(s) added to {HISTORY}")
    else:
        show(read(), args.plot)


if __name__ == "__main__":
    main()
