"""The ``parsph study`` run: the planned cases one after another (a scene shared by
several knobs runs once), a progress line each, then the outputs."""
from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

from parsph.errors import SceneError, Stopped
from parsph.study.case import case_result
from parsph.study.plan import parse_names, parse_sizes, plan
from parsph.study.report import write_outputs
from parsph.study.tables import KNOBS, METRICS, PROBLEMS, SCENES, Case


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
            try:
                seen[key] = case_result(case, comm, ranks)
            except Stopped as exc:  # keep the finished cases, then stop
                if rows:
                    write_outputs(rows, Path(out), cmd, mode, ranks, time.perf_counter() - t0)
                kept = f"the finished are in {out}/study.csv" if rows else "none finished"
                raise Stopped(f"{exc}: the study stopped after {len(rows)} of {len(cases)} "
                              f"cases ({kept})") from None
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
