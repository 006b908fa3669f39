"""The benchmark machinery (not its speed): cases run, report their accuracy,
and the cost-against-N fit recovers a known law."""
import json

import numpy as np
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


def test_volume_model_recovers_its_laws():
    """Synthetic volumes p2p = 5e3 (N/P)^(2/3) bytes, allgather = 1.5 N (P-1)/P + 2e3 (P-1):
    the fit returns both, and the projection follows them."""
    n = 10**6
    measured = {p: {"p2p_MB": 5e3 * (n / p) ** (2 / 3) / 1e6,
                    "gathered_MB": (1.5 * n * (p - 1) / p + 2e3 * (p - 1)) / 1e6}
                for p in (2, 4, 8, 16)}
    m = bench.volume_model(n, measured, 10.0)
    assert abs(m["fit"]["p2p_q_free"] - 2 / 3) < 1e-9
    assert abs(m["fit"]["gathered_c1"] - 1.5) < 1e-9 and abs(m["fit"]["gathered_c2"] - 2e3) < 1e-6
    row = next(r for r in m["projection"] if r["particles"] == 10**8 and r["ranks"] == 256)
    assert abs(row["p2p_MB"] - 5e3 * (1e8 / 256) ** (2 / 3) / 1e6) < 1e-9
    assert abs(row["compute_seconds"] - 1e8 / 256 * 10e-6) < 1e-9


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
