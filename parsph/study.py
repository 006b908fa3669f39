"""``parsph study``: what accuracy costs in time.

Each case is one reference problem run with one accuracy knob changed from the
scene's default. It yields one or more errors (against an exact solution or a
conservation law) and two costs: wall seconds per particle update (one
particle through one accepted step, numba compilation excluded by an untimed
warm-up run of the same case) and wall seconds per particle for the whole run
(what a smaller Courant factor really costs: more steps, not dearer ones).
The results go to study.csv, study.md and one Pareto plot per error measure.
"""
from __future__ import annotations

import csv
import json
import math
import os
import platform
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from parsph import measure
from parsph.errors import ParsphError, SceneError

#: problem -> catalogue scene it runs
SCENES = {"sod": "sod", "sedov": "sedov", "forces": "plummer", "evrard": "evrard",
          "polytrope": "polytrope"}
PROBLEMS = tuple(SCENES)
#: problem -> the scene key that sets its size
SIZE_KEY = {"sod": "initial.n_left", "sedov": "initial.n", "forces": "initial.n",
            "evrard": "initial.n", "polytrope": "initial.n"}
#: the error measures of each problem, in table order (names as in study.csv)
METRICS = {"sod": ("L1_rho", "L1_v"), "sedov": ("shock_radius", "energy"),
           "forces": ("rms_force",), "evrard": ("energy", "energy_int"), "polytrope": ("r90_drift",)}
METRIC_TITLES = {"L1_rho": "L1 density vs exact Riemann", "L1_v": "L1 velocity vs exact Riemann",
                 "shock_radius": "shock radius / Sedov-Taylor - 1 (plotted: magnitude)",
                 "energy": "max |dE / E| over the run",
                 "energy_int": "max |dE / E| over the run, time-integrated Omega",
                 "rms_force": "rms relative force error vs direct summation",
                 "r90_drift": "max |r90 / r90(0) - 1| (90% mass radius)"}
GRAVITY = ("forces", "evrard", "polytrope")
HYDRO = ("sod", "sedov")
#: which problems each knob affects (a knob is only swept where it changes the answer)
KNOB_PROBLEMS = {"theta": GRAVITY, "criterion": GRAVITY, "quadrupole": GRAVITY,
                 "n_neigh": HYDRO, "kernel": HYDRO, "h_method": HYDRO, "courant": HYDRO,
                 "integrator": HYDRO, "block": ("sedov", "evrard")}
KNOBS = tuple(KNOB_PROBLEMS)
#: sizes (per axis for sedov, left-state particles for sod, particles otherwise)
#: and end times that differ from the scene's, per mode
SIZES = {"quick": {"sod": 128, "sedov": 16, "forces": 10000, "evrard": 1000, "polytrope": 1000},
         "standard": {"sod": 256, "sedov": 20, "forces": 10000, "evrard": 2000,
                      "polytrope": 2000},
         "full": {"sod": 512, "sedov": 24, "forces": 10000, "evrard": 10000, "polytrope": 5000}}
T_END = {"quick": {"evrard": 1.5, "polytrope": 3.0}, "standard": {"polytrope": 5.0}, "full": {}}
#: knob values: quick sweeps three (or two) points, the other modes more
VALUES = {
    "theta": {"quick": (0.8, 0.5, 0.3), "full": (1.0, 0.8, 0.6, 0.5, 0.4, 0.3, 0.2)},
    "criterion": {"quick": ("geometric", 0.01, 0.001),
                  "full": ("geometric", 0.02, 0.005, 0.0025, 0.001, 0.0003)},
    "quadrupole": {"quick": (False, True)},
    "n_neigh": {"quick": {"sod": (3, 4, 6), "sedov": (32, 50, 80)},
                "full": {"sod": (3, 4, 5, 6, 8), "sedov": (32, 40, 50, 64, 80, 100)}},
    "kernel": {"quick": ("cubic", "gaussian")},
    "h_method": {"quick": ("exact", "iterative")},
    "courant": {"quick": (0.5, 0.3, 0.15), "full": (0.6, 0.45, 0.3, 0.2, 0.1)},
    # Heun's error control sets its step count: its default 1e-3 takes 16x the
    # leapfrog's steps on the Sedov blast, so quick mode uses the loosest tolerance
    "integrator": {"quick": ("leapfrog", 0.03), "full": ("leapfrog", 0.03, 0.01, 0.001)},
    # block time steps: levels (0: one global step), "L/2" with the tighter limiter
    "block": {"quick": (0, 4), "full": (0, 2, 3, 4, "4/2", 5, "5/2")},
}


@dataclass(frozen=True)
class Case:
    problem: str
    knob: str
    value: str  # as shown in tables and plot labels
    sets: tuple[str, ...]  # scene overrides, size and knob included


# ---- choosing the cases ---------------------------------------------------
def parse_names(text: str | None, allowed: tuple[str, ...], what: str) -> list[str]:
    """A comma list of names, each checked against ``allowed`` (SceneError: exit 2)."""
    if not text:
        return list(allowed)
    names = [t.strip() for t in text.split(",") if t.strip()]
    for name in names:
        if name not in allowed:
            raise SceneError(f"unknown {what} '{name}': allowed {', '.join(allowed)}")
    return names


def parse_sizes(text: str | None, mode: str, problems: list[str]) -> dict[str, int]:
    """--n: a factor on the particle number ('2', '0.5') or sizes per problem
    ('sod=256,sedov=20'); sedov's lattice side scales as the cube root."""
    sizes = dict(SIZES[mode])
    if not text:
        return sizes
    if "=" not in text:
        try:
            f = float(text)
        except ValueError:
            raise SceneError(f"--n {text!r}: a factor such as 2 or 0.5, or sizes such as "
                             "sod=256,sedov=20") from None
        if not f > 0:
            raise SceneError(f"--n {text!r}: the factor must be positive")
        return {p: max(4, round(n * (f ** (1 / 3) if p == "sedov" else f)))
                for p, n in sizes.items()}
    for item in text.split(","):
        name, _, value = item.partition("=")
        parse_names(name.strip(), PROBLEMS, "problem")
        if not value.strip().isdigit() or int(value) < 4:
            raise SceneError(f"--n {item!r}: the size must be an integer >= 4")
        sizes[name.strip()] = int(value)
    return sizes


def knob_sets(knob: str, value) -> tuple[str, list[str]]:
    """The label and scene overrides of one knob value."""
    if knob == "theta":
        return f"{value:g}", ["gravity.criterion=geometric", f"gravity.theta={value}"]
    if knob == "criterion":
        if value == "geometric":
            return "geometric 0.5", ["gravity.criterion=geometric", "gravity.theta=0.5"]
        return f"relative {value:g}", ["gravity.criterion=relative", f"gravity.alpha={value}"]
    if knob == "quadrupole":
        return ("on" if value else "off"), [f"gravity.quadrupole={str(value).lower()}"]
    if knob == "courant":
        return f"{value:g}", [f"integrator.courant={value}"]
    if knob == "integrator":
        if value == "leapfrog":
            return value, ["integrator.kind=leapfrog"]
        return f"heun {value:g}", ["integrator.kind=heun", f"integrator.tolerance={value}"]
    if knob == "block":
        levels, _, ratio = str(value).partition("/")
        if levels == "0":
            return "global steps", ["integrator.block_levels=0"]
        return (f"{levels} levels" + (f", ratio {ratio}" if ratio else ""),
                [f"integrator.block_levels={levels}"] +
                ([f"integrator.block_ratio={ratio}"] if ratio else []))
    return f"{value}", [f"hydro.{knob}={value}"]


def knob_values(knob: str, problem: str, mode: str) -> list:
    table = VALUES[knob]
    values = table.get(mode, table.get("full", table["quick"])) if mode != "quick" \
        else table["quick"]
    return list(values[problem] if isinstance(values, dict) else values)


def plan(problems: list[str], knobs: list[str], mode: str, sizes: dict[str, int]) -> list[Case]:
    """Every (problem, knob, value) the options ask for, knobs only where they act."""
    cases = []
    for problem in problems:
        base = [f"{SIZE_KEY[problem]}={sizes[problem]}"]
        if problem in T_END[mode]:
            base.append(f"run.t_end={T_END[mode][problem]}")
        if problem != "polytrope":  # the polytrope's drift is read from its snapshots
            base.append("run.snapshots=false")
        else:  # the unrelaxed lattice star: a knob's effect on the drift, without one
            # relaxation per knob value (each would relax its own star)
            base += ["initial.base=lattice", "initial.relax=0"]
        for knob in knobs:
            if problem not in KNOB_PROBLEMS[knob]:
                continue
            for value in knob_values(knob, problem, mode):
                label, sets = knob_sets(knob, value)
                cases.append(Case(problem, knob, label, tuple(base + sets)))
    if not cases:
        pairs = "; ".join(f"{k}: {', '.join(v)}" for k, v in KNOB_PROBLEMS.items())
        raise SceneError(f"no selected knob acts on the selected problems ({pairs})")
    return cases


# ---- running one case -----------------------------------------------------
def _shared_tmp(dom) -> tempfile.TemporaryDirectory | None:
    """One temporary folder for all ranks (made on the root)."""
    return tempfile.TemporaryDirectory(prefix="parsph_study_") if dom.is_root else None


def run_case(case: Case, comm) -> dict:
    """Errors and costs of one case on the ranks of ``comm`` (collective)."""
    from parsph.parallel import Domain

    dom = Domain(comm)
    holder = _shared_tmp(dom)
    tmp = dom.bcast(holder.name if holder else None)
    try:
        if case.problem == "forces":
            return _forces_case(case, comm, tmp)
        return _run_problem(case, comm, tmp)
    finally:
        dom.barrier()
        if holder:
            holder.cleanup()


def _simulation(case: Case, comm, out_dir: str, extra: list[str] = ()):
    from parsph.prepare import simulation
    from parsph.scene import load_scene

    scene = load_scene(SCENES[case.problem], list(case.sets) + list(extra))
    return simulation(scene, comm=comm, out_dir=out_dir, quiet=True)


def _run_problem(case: Case, comm, tmp: str) -> dict:
    # an untimed two-step run loads (or compiles) every kernel this variant uses
    warm = os.path.join(tmp, "warm")
    measure.warm(_simulation(case, comm, warm, ["run.max_steps=2", "run.snapshots=false"]).run)
    sim = _simulation(case, comm, os.path.join(tmp, "run"))
    result, wall = measure.timed(sim.run)
    n = sim.domain.n_total()
    step_s = sim.output.step_seconds
    updates = max(measure.particle_updates(sim), 1)  # a block step is a cycle
    out = {"particles": n, "steps": result.steps, "wall_s": wall,
           "s_per_update": step_s / updates, "s_per_particle": step_s / n}
    out.update(MEASURES[case.problem](sim, Path(tmp) / "run"))
    return out


def _forces_case(case: Case, comm, tmp: str, repeats: int = 5) -> dict:
    """Tree forces on the Plummer set against direct summation; the cost is the
    gravity phase of one force evaluation (fastest of ``repeats``)."""
    from parsph.analysis.errors import force_error

    sim = _simulation(case, comm, tmp)
    # loads the kernels; the relative criterion gets its |a_old|
    measure.warm(sim.initialise)
    _, best = measure.timed(lambda: sim.evaluate(sim.store["vel"], None), repeats=repeats,
                            clock=lambda: sim.timers.total.get("gravity", 0.0),
                            agree=sim.domain.max)
    sim.output.close()
    n = sim.domain.n_total()
    return {"particles": n, "steps": 0, "wall_s": best, "s_per_update": best / n,
            "s_per_particle": best / n, "rms_force": force_error(sim)}


def _gathered(sim, *names: str) -> list[np.ndarray]:
    return [sim.domain.allgatherv(sim.store[k]) for k in names]


def _measure_sod(sim, run_dir: Path) -> dict:
    from parsph.analysis.errors import sod_l1

    pos, rho, vel = _gathered(sim, "pos", "rho", "vel")
    l1_rho, l1_v = sod_l1(pos[:, 0], rho, vel[:, 0], sim.t, sim.scene.eos.gamma)
    return {"L1_rho": l1_rho, "L1_v": l1_v}


def _measure_sedov(sim, run_dir: Path) -> dict:
    from parsph.analysis.errors import read_diagnostics, relative_drift, sedov_radius_error

    pos, vel, mass = _gathered(sim, "pos", "vel", "mass")
    sc = sim.scene
    err = sedov_radius_error(pos, vel, mass, sim.t, sc.initial.energy, sc.initial.rho,
                             sc.eos.gamma, sc.domain.dim)
    return {"shock_radius": err,  # signed: a minimum of |err| may be a change of sign
            "energy": relative_drift(sim.domain.bcast(
                read_diagnostics(run_dir)["E_tot"] if sim.domain.is_root else None))}


def _measure_evrard(sim, run_dir: Path) -> dict:
    from parsph.analysis.errors import read_diagnostics, relative_drift

    d = sim.domain.bcast(read_diagnostics(run_dir) if sim.domain.is_root else None)
    # E_tot omits the dh/dt terms of the force; E_tot_int integrates Omega in time,
    # so it isolates the tree and time-step errors
    return {"energy": relative_drift(d["E_tot"]), "energy_int": relative_drift(d["E_tot_int"])}


def _measure_polytrope(sim, run_dir: Path) -> dict:
    from parsph.analysis.errors import lagrangian_radii, relative_drift
    from parsph.io.snapshot import read_snapshot

    def r90(path):
        d = read_snapshot(path)
        return lagrangian_radii(d["Coordinates"], d["Masses"], (0.9,))[0]

    radii = [r90(p) for p in sorted(run_dir.glob("snap_*.h5"))] if sim.domain.is_root else None
    return {"r90_drift": relative_drift(sim.domain.bcast(radii))}


MEASURES = {"sod": _measure_sod, "sedov": _measure_sedov, "evrard": _measure_evrard,
            "polytrope": _measure_polytrope}


def _run_under_mpirun(case: Case, ranks: int) -> dict:
    """The case in a fresh ``mpirun -n ranks`` job (as ``parsph bench --scaling`` does)."""
    from parsph.parallel.launch import mpirun, run_ranks

    if mpirun() is None:
        raise ParsphError("--ranks needs mpirun on the PATH")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "case.json")
        proc = run_ranks(ranks, [sys.executable, "-m", "parsph.study", json.dumps(asdict(case)),
                                 out])
        if proc.returncode != 0:
            return {"failed": (proc.stderr.strip().splitlines() or ["mpirun failed"])[-1]}
        with open(out) as f:
            return json.load(f)


def _case_result(case: Case, comm, ranks: int) -> dict:
    """One case's result; a run that the code stops (unstable setting) is a row
    with its reason instead of numbers."""
    if ranks > 1:
        return _run_under_mpirun(case, ranks)
    try:
        return run_case(case, comm)
    except ParsphError as exc:
        return {"failed": str(exc).splitlines()[0]}


# ---- the study ----------------------------------------------------------
def command_line(problems, knobs, mode, n_text, ranks, out) -> str:
    """The command that reproduces a study, options spelled out."""
    parts = ["parsph study", f"--problems {','.join(problems)}", f"--knobs {','.join(knobs)}"]
    parts += {"quick": ["--quick"], "full": ["--full"]}.get(mode, [])
    parts += ([f"--n {n_text}"] if n_text else []) + ([f"--ranks {ranks}"] if ranks > 1 else [])
    return " ".join(parts + [f"--out {out}"])


def run_study(problems: str | None, knobs: str | None, mode: str, n_text: str | None,
              ranks: int, out: str, comm) -> list[dict]:
    """Run every case, print a line per case, write study.csv, study.md and the plots."""
    probs = parse_names(problems, PROBLEMS, "problem")
    knob_list = parse_names(knobs, KNOBS, "knob")
    if ranks < 1:
        raise SceneError(f"--ranks {ranks}: at least 1")
    if comm.Get_size() > 1:
        raise SceneError("run 'parsph study' as one process; --ranks P runs each case on P ranks")
    cases = plan(probs, knob_list, mode, parse_sizes(n_text, mode, probs))
    cmd = command_line(probs, knob_list, mode, n_text, ranks, out)
    print(f"reproduce with: {cmd}", flush=True)
    print(f"{len(cases)} cases, mode {mode}, {ranks} rank(s) per case", flush=True)
    rows, seen, t0 = [], {}, time.perf_counter()
    for i, case in enumerate(cases, 1):
        key = scene_key(case)  # the default shared by several knobs runs once
        if key not in seen:
            seen[key] = _case_result(case, comm, ranks)
        row = {**asdict(case), **seen[key]}
        rows.append(row)
        print(f"[{i:>3}/{len(cases)}] {progress_line(row)}", flush=True)
    total = time.perf_counter() - t0
    write_outputs(rows, Path(out), cmd, mode, ranks, total)
    print(f"study done in {total:.0f} s: {out}/study.csv, {out}/study.md, "
          f"{out}/study_*.png", flush=True)
    return rows


def scene_key(case: Case) -> str:
    """The scene a case runs, spelled canonically: cases that differ only in how
    they state a default (kernel=cubic, n_neigh=50) share one run."""
    import dataclasses

    from parsph.scene import load_scene

    scene = load_scene(SCENES[case.problem], list(case.sets))
    return repr(dataclasses.replace(scene, source={}))  # resolved values, defaults included


def progress_line(row: dict) -> str:
    head = f"{row['problem']:<9} {row['knob']:<10} {row['value']:<14}"
    if "failed" in row:
        return f"{head} failed: {row['failed']}"
    errs = "  ".join(f"{m} {row[m]:.3g}" for m in METRICS[row["problem"]])
    return (f"{head} {errs}  | {row['s_per_update'] * 1e6:.3g} us/update, "
            f"{row['steps']} steps, N = {row['particles']}, {row['wall_s']:.1f} s")


# ---- outputs --------------------------------------------------------------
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


def _worker(argv: list[str]) -> int:
    """Entry point of one case under mpirun: ``python -m parsph.study CASE_JSON OUT``."""
    from parsph.parallel.domain import world

    raw = json.loads(argv[0])
    case = Case(raw["problem"], raw["knob"], raw["value"], tuple(raw["sets"]))
    comm = world()
    try:
        result = run_case(case, comm)
    except ParsphError as exc:
        result = {"failed": str(exc).splitlines()[0]}
    if comm.Get_rank() == 0:
        with open(argv[1], "w") as f:
            json.dump(result, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(_worker(sys.argv[1:]))
