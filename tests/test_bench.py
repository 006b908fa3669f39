"""The benchmark machinery (not its speed): cases run, report their accuracy,
and the cost-against-N fit recovers a known law."""
import json

import numpy as np
import pytest
from mpi4py import MPI

from parsph import bench


def test_bench_reports_accuracy_beside_speed(tmp_path):
    out = tmp_path / "plummer.json"
    r = bench.run_bench("plummer", 2000, 2, str(out), MPI.COMM_SELF)
    assert r["particles"] == 2000 and r["updates_per_second"] > 0
    assert r["rms_force_error"] < 1e-2  # theta 0.5 with quadrupoles
    assert 0.0 <= r["energy_error"] < 1e-4  # two steps of a virialised sphere
    assert json.loads(out.read_text())["case"] == "plummer"
    h = bench.run_bench("hydro_box", 10, 2, None, MPI.COMM_SELF)
    assert h["particles"] == 1000 and "rms_force_error" not in h
    assert h["energy_error"] < 1e-4  # kinetic + thermal: SPH conserves it to dt^2
    # the machine score measured around the timed steps, and the rate divided by it
    m = h["machine_score"]
    assert set(m) == {"before", "after", "reference", "score"} and m["score"] > 0
    assert abs(h["updates_per_second_per_score"] * m["score"] / h["updates_per_second"] - 1) \
        < 1e-12


def test_machine_score_is_the_mean_ratio_to_the_reference():
    from parsph.bench.machine import REFERENCE, machine_rates, machine_score, scored

    assert abs(machine_score(REFERENCE) - 1.0) < 1e-12
    assert abs(machine_score({k: 2.0 * v for k, v in REFERENCE.items()}) - 2.0) < 1e-12
    # twice the compute, half the memory rate: the geometric mean stays 1
    mixed = dict(zip(REFERENCE, (2.0 * REFERENCE["compute_mevals_per_s"],
                                 0.5 * REFERENCE["memory_gb_per_s"])))
    assert abs(machine_score(mixed) - 1.0) < 1e-12
    rates = machine_rates()
    assert all(np.isfinite(v) and v > 0 for v in rates.values())
    half = {k: 0.5 * v for k, v in REFERENCE.items()}
    assert abs(scored(half, half)["score"] - 0.5) < 1e-12


def test_size_fit_recovers_a_power_law(monkeypatch):
    """With run_bench replaced by t = 3e-6 N^1.2, the fit returns p = 1.2 exactly."""
    def fake(case, n, steps, json_path, comm, sets=None):
        particles = n ** 3 if case in bench.LATTICE else n
        t = 3e-6 * particles ** 1.2
        return {"particles": particles, "seconds_per_step": t, "updates_per_second":
                particles / t, "phases_seconds_per_step": {}}

    monkeypatch.setattr(bench.sizes, "run_bench", fake)  # the name size_bench calls
    r = bench.size_bench("plummer", [10000, 100000, 1000000], 1, None, MPI.COMM_SELF)
    assert abs(r["power_law"]["p"] - 1.2) < 1e-9 and r["power_law"]["max_rel_dev"] < 1e-9
    assert r["linear"]["max_rel_dev"] > 0.3  # a linear law does not fit N^1.2
    r = bench.size_bench("hydro_box", [8000, 64000], 1, None, MPI.COMM_SELF)
    assert [row["particles"] for row in r["rows"]] == [8000, 64000]  # 20^3 and 40^3
    assert np.isfinite(r["n_log_n"]["b"])


def _synthetic(points: dict[int, int], a=5e3, b=6.4e3, c=1.6e3, k=19.0, s=1.0) -> dict:
    """Volumes per rank and step that follow the model's laws exactly: p2p = a (N/P)^(2/3),
    collective = b P + c bytes, messages = k P^s ({ranks: particles})."""
    return {p: {"particles": n, "p2p_MB": a * (n / p) ** (2 / 3) / 1e6,
                "collective_MB": (b * p + c) / 1e6, "messages": k * p ** s,
                "ghosts": 13.0 * (n / p) ** (2 / 3)} for p, n in points.items()}


def test_volume_model_recovers_its_laws():
    """Strong (fixed N) and weak (N = 8000 P) synthetic series: the fit returns a, b, c,
    the message law, no growth of the collectives with N, and the projection follows."""
    n = 10**6
    for points in ({p: n for p in (1, 2, 4, 8, 16)}, {p: 8000 * p for p in (1, 2, 4, 8, 16)}):
        m = bench.volume_model(_synthetic(points), 10.0)
        f = m["fit"]
        assert f["fit_ranks"] == [4, 8, 16]  # one rank exchanges nothing; two: a single cut
        assert abs(f["p2p_a"] / 5e3 - 1) < 1e-9 and f["p2p_max_rel_dev"] < 1e-9
        assert abs(f["collective_b"] / 6.4e3 - 1) < 1e-9
        assert abs(f["collective_c"] / 1.6e3 - 1) < 1e-9
        assert abs(f["messages_k"] / 19 - 1) < 1e-9 and abs(f["messages_s"] - 1) < 1e-9
        assert abs(f["ghosts_g"] / 13 - 1) < 1e-9
    assert abs(bench.volume_model(_synthetic({p: n for p in (2, 4, 8, 16)}), 10.0)
               ["fit"]["p2p_q_free"] - 2 / 3) < 1e-9
    assert np.isnan(f["p2p_q_free"])  # the weak series: N/P does not vary
    assert abs(f["p2p_s_weak"]) < 1e-9  # and the surface law keeps p2p constant in it
    row = next(r for r in m["projection"] if r["particles"] == 10**8 and r["ranks"] == 256)
    assert abs(row["p2p_MB"] - 5e3 * (1e8 / 256) ** (2 / 3) / 1e6) < 1e-9
    assert abs(row["collective_MB"] - (6.4e3 * 256 + 1.6e3) / 1e6) < 1e-12
    assert abs(row["compute_seconds"] - 1e8 / 256 * 10e-6) < 1e-9
    comm = (row["p2p_MB"] + row["collective_MB"]) * 1e6 / 10e9 + 19 * 256 * 2e-6
    assert abs(row["comm_seconds"] / comm - 1) < 1e-12


def test_collective_growth_with_n_across_series():
    """Two strong series (N = 10^5, 4x10^5) and a weak one: collectives of b P + c give
    exponent 0 at every shared rank count; with 0.5 bytes per particle of N on top, the
    exponent shows it."""
    from parsph.bench.comm_model import collective_growth_with_n

    strong = [_synthetic({p: n for p in (2, 4, 8, 16)}) for n in (10**5, 4 * 10**5)]
    weak = _synthetic({p: 8000 * p for p in (1, 2, 4, 8, 16)})
    rows = collective_growth_with_n(strong + [weak])
    assert [r["ranks"] for r in rows] == [2, 4, 8, 16]
    assert all(abs(r["exponent"]) < 1e-9 for r in rows)
    for series in strong:
        for m in series.values():
            m["collective_MB"] += 0.5 * m["particles"] / 1e6
    grown = collective_growth_with_n(strong)
    assert all(r["exponent"] > 0.4 for r in grown)  # 0.49 at -n 16, where b P + c weighs most


def test_particles_per_rank_threshold():
    """Only fixed costs (no surface bytes): comm = (b P + c) / 10 GB/s + k P x 2 us, so the
    threshold is comm / (0.1 x t_particle) exactly; with surface bytes, comm is 10% there."""
    fit = {"p2p_a": 0.0, "collective_b": 1e4, "collective_c": 2e3, "messages_k": 20.0,
           "messages_s": 0.5}
    for ranks in (64, 1024):
        comm = (1e4 * ranks + 2e3) / 10e9 + 20.0 * ranks ** 0.5 * 2e-6
        n = bench.particles_per_rank_threshold(fit, ranks, 10.0)
        assert abs(n / (comm / (0.1 * 10e-6)) - 1) < 1e-9
    fit["p2p_a"] = 5e3
    n64 = bench.particles_per_rank_threshold(fit, 64, 10.0)
    n1024 = bench.particles_per_rank_threshold(fit, 1024, 10.0)
    assert n1024 > n64  # the collectives and messages grow with P
    from parsph.bench.comm_model import step_cost
    assert abs(step_cost(fit, n64, 64, 10.0)["comm_fraction"] - 0.1) < 1e-9
    m = bench.volume_model(_synthetic({p: 10**6 for p in (2, 4, 8, 16)}), 10.0)
    assert set(m["particles_per_rank_threshold"]) == {"64", "256", "1024"}
    flat = m["particles_per_rank_threshold_messages_saturated"]  # 19 x 16 messages from -n 16 on
    assert flat["64"] < m["particles_per_rank_threshold"]["64"]


def test_single_rank_bench_reports_memory_and_traffic():
    """One rank: no exchange, and the memory fields are there and plausible (the store holds
    at least 8 bytes per particle per field; the process's RSS exceeds the store's)."""
    from parsph.bench.traffic import store_bytes

    r = bench.run_bench("hydro_box", 10, 1, None, MPI.COMM_SELF)
    store = r["store_bytes_per_rank"][0]
    assert store >= 1000 * 8 * 10
    assert r["peak_rss_per_rank"][0] >= r["rss_per_rank"][0] > store
    assert r["p2p_received_per_rank_per_step"] == [0.0]
    assert r["collective_received_per_rank_per_step"] == [0.0]
    assert r["messages_sent_per_rank_per_step"] == [0.0]

    class Store:  # the two members store_bytes uses
        names = ["x", "m"]

        def __getitem__(self, name):
            return np.zeros((7, 3) if name == "x" else 7)

    assert store_bytes(Store()) == 7 * 3 * 8 + 7 * 8


def test_weak_sizes_are_particles_or_lattice_points():
    from parsph.bench.volume import _sizes, case_size

    assert case_size("evrard", 16000) == 16000 and case_size("hydro_box", 8000 * 8) == 40
    assert _sizes("hydro_box", None, [1, 8], 8000) == {1: 20, 8: 40}
    assert _sizes("evrard", 32000, [1, 4], None) == {1: 32000, 4: 32000}


def test_launch_spells_one_mpirun_command():
    """One rank runs the command as it is; more ranks go through mpirun, oversubscribed,
    with OpenMPI's root consent in the environment."""
    from parsph.parallel import launch

    argv = ["python", "-m", "parsph", "bench", "plummer"]
    assert launch.mpirun_command(1, argv) == argv
    if launch.mpirun() is not None:
        cmd = launch.mpirun_command(3, argv)
        assert cmd[1:4] == ["--oversubscribe", "-n", "3"] and cmd[4:] == argv
    env = launch.launch_env({"X_EXTRA": "1"})
    assert env["OMPI_ALLOW_RUN_AS_ROOT"] == "1" and env["OMPI_ALLOW_RUN_AS_ROOT_CONFIRM"] == "1"
    assert env["X_EXTRA"] == "1"


def test_timed_keeps_the_fastest_and_the_last_result():
    from parsph import measure

    ticks = iter([0.0, 5.0, 10.0, 12.0, 20.0, 27.0])  # calls taking 5, 2 and 7 s
    calls = []
    result, best = measure.timed(lambda: calls.append(1) or len(calls), repeats=3,
                                 clock=lambda: next(ticks), agree=lambda s: 10 * s)
    assert (result, best) == (3, 20.0)
    assert measure.warm(lambda: None) >= 0.0


def test_bench_history_keeps_the_rate_per_score(tmp_path):
    """A bench result becomes one history line (parsph.bench.history), and the table
    and trend plot of tools/bench_history.py come from the lines."""
    import importlib.util
    from pathlib import Path

    from parsph.bench.history import append, read, record
    from parsph.errors import ParsphError

    spec = importlib.util.spec_from_file_location(
        "bench_history", Path(__file__).resolve().parents[1] / "tools" / "bench_history.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    result = {"case": "hydro_box", "particles": 64000, "ranks": 1, "updates_per_second": 1.5e5,
              "machine_score": {"score": 1.25}, "updates_per_second_per_score": 1.2e5}
    line = record(result, commit="abc1234")
    assert line["updates_per_second_per_score"] == 120000 and line["machine_score"] == 1.25
    path = tmp_path / "sub" / "history.jsonl"
    assert append(path, [result, result]) == 2
    rows = read(path)
    assert [dict(r, date="", commit="") for r in rows] == [dict(line, date="", commit="")] * 2
    tool.show(rows, str(tmp_path / "trend.png"))
    assert (tmp_path / "trend.png").stat().st_size > 1000
    # a run with overrides is a series of its own, named by them
    threaded = record(dict(result, sets=["run.threads=2"]), commit="abc1234")
    assert threaded["sets"] == ["run.threads=2"] and "sets" not in line
    assert tool.label(threaded) == "hydro_box run.threads=2" and tool.label(line) == "hydro_box"
    with pytest.raises(ParsphError):
        record({"case": "block"})
    path.write_text("{not json\n")
    with pytest.raises(ParsphError, match="line 1"):
        read(path)


def test_bench_history_flag_appends_one_line(tmp_path):
    """parsph bench CASE --history FILE appends the run's own line (rate, score, commit);
    with a bench that keeps no such figure it is a one-line error."""
    import subprocess
    import sys

    path = tmp_path / "history.jsonl"
    cmd = [sys.executable, "-m", "parsph", "bench", "hydro_box", "--n", "8", "--steps", "1",
           "--history", str(path)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    (row,) = [json.loads(line) for line in path.read_text().splitlines()]
    assert row["case"] == "hydro_box" and row["particles"] == 512 and row["ranks"] == 1
    assert row["machine_score"] > 0 and row["updates_per_second"] > 0
    assert abs(row["updates_per_second_per_score"] * row["machine_score"]
               / row["updates_per_second"] - 1) < 0.01
    p = subprocess.run(cmd + ["--block", "2"], capture_output=True, text=True, timeout=300)
    assert p.returncode != 0 and "Traceback" not in p.stderr and "--history" in p.stderr


@pytest.mark.parametrize("args", [
    ["--steps", "0"], ["--steps", "-1"], ["--n", "0"], ["--block", "0"], ["--volume", "a"],
    ["--volume", "0,2"], ["--sizes", "x"], ["--sizes", "1"],
    ["--volume-compare", "/nonexistent.json"], ["--weak", "0", "--volume", "2"],
    ["--history", "/proc/nonexistent/history.jsonl"], ["--history", "."]])
def test_bench_rejects_bad_arguments_in_one_line(args, tmp_path):
    """Counts below their least value, unreadable inputs and an unwritable history end in
    one line before any run."""
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "parsph", "bench", "hydro_box", *args],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode != 0 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()[-1]) > 10 and "error" in p.stderr
