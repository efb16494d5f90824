"""The whole-run benchmark's analysis: critical path, per-rule sums, headline RMSEs."""

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.fixture(scope="module")
def bench():
    import sys

    sys.path.insert(0, str(BENCH))
    try:
        spec = importlib.util.spec_from_file_location("bench_full", BENCH / "bench_full.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.path.remove(str(BENCH))


def _job(name, start, end, inputs=(), outputs=(), cpu=1.0, flops=0.0, stage="s"):
    return {
        "name": name,
        "rule": name.rstrip("0123456789"),
        "stage": stage,
        "start_ms": start * 1000,
        "end_ms": end * 1000,
        "wall_s": float(end - start),
        "cpu_s": cpu,
        "input": list(inputs),
        "output": list(outputs),
        "work": {"flops": flops},
    }


def test_the_critical_path_follows_the_input_that_came_last(bench):
    jobs = [
        _job("a", 0, 10, outputs=["a.out"]),
        _job("slow", 10, 30, inputs=["a.out"], outputs=["slow.out"]),
        _job("quick", 10, 15, inputs=["a.out"], outputs=["quick.out"]),
        _job("side", 0, 25, outputs=["side.out"]),
        _job("end", 30, 40, inputs=["slow.out", "quick.out", "side.out"]),
    ]
    assert [j["name"] for j in bench.critical_path(jobs)] == ["a", "slow", "end"]


def test_rules_sum_their_jobs_and_set_flops_against_the_peak(bench):
    jobs = [
        _job("train1", 0, 10, cpu=10.0, flops=50e9),
        _job("train2", 0, 10, cpu=10.0, flops=50e9),
        _job("plot", 0, 2, cpu=2.0),
    ]
    rules = bench.group(jobs, "rule", peak=10.0)
    assert rules["train"] == {
        "jobs": 2,
        "wall_s": 20.0,
        "cpu_s": 20.0,
        "gflop": 100.0,
        "gflops_per_cpu_s": 5.0,
        "share_of_peak": 0.5,
    }
    assert "share_of_peak" not in rules["plot"]


def test_headline_rmses_are_the_ours_column_of_the_summaries(bench, tmp_path):
    summary = tmp_path / "results/study3/summary.md"
    summary.parent.mkdir(parents=True)
    summary.write_text(
        "# Study 3\n\n| measure | ours | source |\n| --- | --- | --- |\n"
        "| P-Model 3DOF mean RMSE | 3.99° | 5.1° |\n"
        "| G vs G-AVG 3dof | 7.84° vs 9.48° | similar |\n"
        "| touches | 42/48 | 8/8 |\n"
        "| Scenario A RMSE, DRL-Model (deg) | 10.23 | 5.14 |\n"
    )
    assert bench.headline_rmses(tmp_path) == {
        "study3": {
            "P-Model 3DOF mean RMSE": [3.99],
            "G vs G-AVG 3dof": [7.84, 9.48],
            "Scenario A RMSE, DRL-Model (deg)": [10.23],
        }
    }


def test_the_efficiency_is_the_counted_flops_over_cpu_seconds_times_the_sgemm_rate(bench):
    jobs = [_job("train_a1", 0, 10, flops=3e12), _job("plot1", 10, 11)]
    sac = {"DRL1": {"updates": 1000, "update_mflop": 1000.0, "flops": 1e12}}
    out = bench.efficiency({"cpu_s": 100.0}, jobs, sac, peak=80.0)
    assert out["flops"] == 4e12
    assert out["efficiency"] == 0.5  # 4e12 / (100 s x 80e9 FLOP/s)
    assert out["efficiency_how"]["trainer_flops"] == 3e12 and out["sgemm_gflops"] == 80.0


def test_the_schedule_counts_the_time_the_hypervisor_stole(bench):
    """/proc/stat's first line in USER_HZ; a run of 100 s wall on 2 cores with 187 s of
    CPU and 13 s stolen from the machine is at 1.07 of CPU per core, 1.00 with the steal."""
    from common import machine_cpu_seconds

    before = machine_cpu_seconds("cpu  1000 0 100 500 0 0 0 200 0 0\ncpu0 1 2 3\n")
    assert before == {
        "user": 10.0,
        "nice": 0.0,
        "system": 1.0,
        "idle": 5.0,
        "iowait": 0.0,
        "irq": 0.0,
        "softirq": 0.0,
        "steal": 2.0,
    }
    assert machine_cpu_seconds("intr 1 2 3\n") is None
    run = {
        "wall_s": 100.0,
        "cpu_s": 187.0,
        "machine_cpu_s": {"user": 185.0, "nice": 0.0, "system": 6.0, "steal": 13.0},
    }
    out = bench.schedule(run, cores=2)
    assert out["wall_over_cpu_per_core"] == pytest.approx(1.07, abs=1e-3)
    assert out["wall_over_cpu_and_steal_per_core"] == 1.0
    assert out["steal_share"] == 0.065
    assert out["others_cpu_share"] == 0.02
    assert bench.schedule({"wall_s": 10.0, "cpu_s": 20.0}, cores=2) == {
        "wall_over_cpu_per_core": 1.0
    }
