"""Running one case of ``parsph study``: an untimed warm-up, the timed run, its
costs and errors, on the ranks of this job or in a fresh ``mpirun`` job."""
from __future__ import annotations

import json
import os
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path

from parsph import measure
from parsph.errors import ParsphError, Stopped
from parsph.study.measures import MEASURES
from parsph.study.tables import SCENES, Case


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
    ran = []
    measure.warm(lambda: ran.append(_simulation(case, comm, warm, ["run.max_steps=2",
                                                                  "run.snapshots=false"]).run()))
    sim = _simulation(case, comm, os.path.join(tmp, "run"))
    result, wall = measure.timed(sim.run)
    if any(r.stopped == "signal" for r in ran + [result]):
        # a run cut short by a stop signal measures nothing: the study ends here
        raise Stopped(f"a stop signal ended the case {case.problem}, {case.knob} = "
                      f"{case.value}, before its end")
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


def case_or_failure(case: Case, comm) -> dict:
    """:func:`run_case`, or for a run that the code stops (unstable setting) a row
    with its reason instead of numbers."""
    try:
        return run_case(case, comm)
    except Stopped:
        raise
    except ParsphError as exc:
        return {"failed": str(exc).splitlines()[0]}


def case_result(case: Case, comm, ranks: int) -> dict:
    """One case's result on ``ranks`` ranks (a fresh mpirun job past one)."""
    if ranks > 1:
        return _run_under_mpirun(case, ranks)
    return case_or_failure(case, comm)
