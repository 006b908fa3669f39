"""``parsph bench CASE``: particle updates per second of one standard case on the
ranks of this job, with the phase times, the bytes each rank exchanged and the
energy error over the timed steps."""
from __future__ import annotations

import platform
import tempfile

import numpy as np

from parsph import measure
from parsph.analysis.errors import force_error
from parsph.bench.machine import machine_rates, scored
from parsph.bench.record import timed_energy, write_json
from parsph.bench.snapshot import snapshot_bench
from parsph.bench.traffic import logged, memory, store_bytes

CASES = {
    "hydro_box": ("box", []),
    "sedov": ("sedov", []),
    "evrard": ("evrard", ["run.t_end=1e9"]),
    "plummer": ("plummer", []),
}
#: lattice points per axis (hydro_box, sedov) or particles (evrard, plummer) when --n is not given
DEFAULT_N = {"hydro_box": 40, "sedov": 32, "evrard": 51000, "plummer": 100000}
#: cases whose --n counts lattice points per axis
LATTICE = ("hydro_box", "sedov")
#: untimed steps before the timed ones: the second evaluation is the first the skin
#: lists of the k-th search serve (they are built in the first), so on a fresh numba
#: cache their kernels compile there (one warm-up step left that compile in the timed
#: steps: an Evrard h search of 187-272 ms a step against 45-90)
WARM_STEPS = 2
#: the per-rank columns that are rates per timed step (the JSON key says so);
#: ghosts, imported nodes and memory are levels, named without it
PER_STEP = {k: "_per_step" for k in (
    "bytes_sent", "bytes_received", "bytes_gathered", "p2p_sent", "p2p_received",
    "collective_sent", "collective_received", "collective_calls", "messages_sent")}


def run_bench(case: str, n: int | None, steps: int, json_path: str | None, comm,
              sets: list[str] | None = None) -> dict:
    """Time ``steps`` steps of ``case`` after two untimed warm-up steps; print the
    report on the root and write it to ``json_path``."""
    from parsph.errors import SceneError
    from parsph.prepare import simulation
    from parsph.scene import load_scene

    if case == "snapshot":
        return snapshot_bench(n or 100, comm, json_path)
    if case not in CASES:
        raise SceneError(f"unknown bench case '{case}': one of {', '.join(CASES)}, snapshot")
    name, case_sets = CASES[case]
    user_sets = tuple(sets or ())  # the run's own overrides: part of its name in the history
    n = n or DEFAULT_N[case]
    sets = case_sets + [f"initial.n={n}", "run.snapshots=false", "run.t_end=1e9",
                        f"run.max_steps={steps + WARM_STEPS}"] + (sets or [])
    scene = load_scene(name, sets)
    with tempfile.TemporaryDirectory() as tmp:
        sim = simulation(scene, comm=comm, out_dir=tmp, quiet=True)
        def warm_up() -> None:  # compiles whatever the first evaluation did not
            sim.initialise()
            for _ in range(WARM_STEPS):
                sim.step()

        compile_s = measure.warm(warm_up)
        # zeroed in place: the engine's parts hold this Timers object, not the attribute
        sim.timers.total = dict.fromkeys(sim.timers.total, 0.0)
        dom = sim.domain
        sent0, recv0, dom.exchange_totals = dom.bytes_sent, dom.bytes_received, {}
        gath0 = dom.bytes_gathered
        steps_logged = logged(dom, lambda: [sim.step() for _ in range(steps)])
        traffic: dict = {}
        before = machine_rates()
        wall, energy = timed_energy(sim, lambda: traffic.update(steps_logged()))
        machine = scored(before, machine_rates())
        sim.output.close()
    nranks = dom.size
    n_total = dom.n_total()
    rate = n_total * steps / wall
    mine = {"bytes_sent": (dom.bytes_sent - sent0) / steps,
            "bytes_received": (dom.bytes_received - recv0) / steps,
            "bytes_gathered": (dom.bytes_gathered - gath0) / steps,
            "ghosts": dom.exchange_totals.get("ghosts", 0) / steps,
            "imported_nodes": dom.exchange_totals.get("imported nodes", 0) / steps,
            "cost": int(sim.store["cost"].sum()),
            **{k: v / steps for k, v in traffic.items()},
            "store_bytes": store_bytes(sim.store), **memory()}
    per_rank = {k: [r[k] for r in dom.allgather(mine)] for k in mine}
    cost = np.array(per_rank.pop("cost"), float)
    result = {
        "case": case, "sets": list(user_sets), "particles": n_total, "ranks": nranks,
        "steps": steps,
        "n_neigh": scene.n_neigh, "seconds_per_step": wall / steps,
        "updates_per_second": rate, "updates_per_second_per_rank": rate / nranks,
        "first_step_seconds_incl_compile": compile_s,
        "phases_seconds_per_step": {k: v / steps for k, v in sim.timers.total.items() if v > 0},
        "machine": platform.processor() or platform.machine(),
        "machine_score": machine,
        "updates_per_second_per_score": rate / machine["score"],
        **{f"{k}_per_rank{PER_STEP.get(k, '')}": v for k, v in per_rank.items()},
        "cost_imbalance": float(cost.max() / cost.mean()),
        "energy_error": energy,
    }
    if scene.gravity is not None:
        result["theta"] = scene.gravity.theta
        result["rms_force_error"] = force_error(sim)
    if sim.domain.is_root:
        _print_report(result, wall)
        write_json(json_path, result)
    return result


def _print_report(result: dict, wall: float) -> None:
    """The lines ``parsph bench CASE`` prints."""
    steps, rate, nranks = result["steps"], result["updates_per_second"], result["ranks"]
    print(f"bench {result['case']}: {result['particles']} particles, {nranks} rank(s), "
          f"N_N = {result['n_neigh']}, {steps} steps")
    print(f"  {rate:,.0f} particle updates/s ({wall / steps * 1e3:.1f} ms/step); "
          f"warm-up steps incl. compile {result['first_step_seconds_incl_compile']:.1f} s")
    m = result["machine_score"]
    print(f"  machine score {m['score']:.2f} (fixed loops before/after, 1.0 = reference): "
          f"{rate / m['score']:,.0f} updates/s per unit score")
    print(f"  energy error over the timed steps {result['energy_error']:.2e} "
          f"(|Delta E| / |E|)")
    if "rms_force_error" in result:
        print(f"  rms force error {result['rms_force_error']:.2e} at theta = "
              f"{result['theta']} (1000 particles against direct summation)")
    for k, v in sorted(result["phases_seconds_per_step"].items(), key=lambda kv: -kv[1]):
        print(f"  {k:<12}{v * 1e3:9.2f} ms/step")
    if nranks > 1:
        _print_traffic(result)


def _print_traffic(result: dict) -> None:
    """Mean (and max) over the ranks of the exchanged bytes, messages and memory."""
    def col(key: str) -> np.ndarray:
        return np.asarray(result[key], float)

    sent = col("bytes_sent_per_rank_per_step")
    print(f"  per rank and step: sent {sent.mean() / 1e6:.3f} MB (max {sent.max() / 1e6:.3f}), "
          f"{col('ghosts_per_rank').mean():.0f} ghosts, "
          f"{col('imported_nodes_per_rank').mean():.0f} imported nodes; cost imbalance "
          f"{result['cost_imbalance']:.3f}")
    print(f"  received per rank and step: p2p "
          f"{col('p2p_received_per_rank_per_step').mean() / 1e6:.3f} MB, collective "
          f"{col('collective_received_per_rank_per_step').mean() / 1e6:.4f} MB; "
          f"{col('messages_sent_per_rank_per_step').mean():.0f} messages sent")
    print(f"  memory per rank: store {col('store_bytes_per_rank').mean() / 1e6:.1f} MB, "
          f"RSS {col('rss_per_rank').mean() / 1e6:.0f} MB, peak RSS "
          f"{col('peak_rss_per_rank').max() / 1e6:.0f} MB (max)")
