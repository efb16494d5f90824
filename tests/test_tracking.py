"""MLflow mirror: concurrent jobs log every run without a locked-database failure."""

import os
import subprocess
import sys
import textwrap

import pytest

from synergy_elbow import tracking

CHILD = textwrap.dedent(
    """
    import sys
    from synergy_elbow.tracking import log_run
    for i in range(int(sys.argv[2])):
        log_run(stage="preprocess", rule="child", wildcards={"worker": sys.argv[1], "i": i},
                params={"a": {"b": i}}, metrics={"x": i})
    """
)


@pytest.fixture
def store(tmp_path, monkeypatch):
    for key in (
        tracking.ENV_URI,
        tracking.ENV_PREFIX,
        tracking.ENV_ENABLED,
        tracking.ENV_INVOCATION,
    ):
        monkeypatch.delenv(key, raising=False)
    uri = tracking.configure_environment({"experiment_prefix": "t"}, tmp_path, invocation="inv-1")
    tracking.init_store()
    return uri


def test_default_uri_is_absolute_sqlite(tmp_path):
    uri = tracking.default_uri(tmp_path)
    assert uri.startswith("sqlite:////") and uri.endswith("results/mlflow/mlflow.db")


def test_concurrent_processes_lose_no_run(store):
    workers = [
        subprocess.Popen(
            [sys.executable, "-c", CHILD, str(w), "4"],
            env=os.environ.copy(),
            stderr=subprocess.PIPE,
            text=True,
        )
        for w in range(3)
    ]
    errors = [p.communicate()[1] for p in workers]
    assert all(p.returncode == 0 for p in workers), errors
    from mlflow.tracking import MlflowClient

    client = MlflowClient(store)
    experiment = client.get_experiment_by_name("t-preprocess")
    runs = client.search_runs([experiment.experiment_id], max_results=100)
    assert len(runs) == 12
    assert {r.info.status for r in runs} == {"FINISHED"}
    assert {r.data.tags["invocation"] for r in runs} == {"inv-1"}
    assert runs[0].data.params["a.b"] in {"0", "1", "2", "3"}


def test_artifacts_land_beside_the_store(store, tmp_path):
    figure = tmp_path / "fig.png"
    figure.write_bytes(b"png")
    run_id = tracking.log_run(stage="synergies", rule="r", artifacts=[figure])
    from mlflow.tracking import MlflowClient

    names = [a.path for a in MlflowClient(store).list_artifacts(run_id)]
    assert names == ["fig.png"]
    assert (tmp_path / "results" / "mlflow" / "artifacts").is_dir()


def test_disabled_tracking_logs_nothing(monkeypatch):
    monkeypatch.setenv(tracking.ENV_ENABLED, "0")
    assert tracking.log_run(stage="data", rule="r") is None


def test_children_are_nested_under_the_rule_run(store):
    parent = tracking.log_run(
        stage="preprocess",
        rule="grid",
        children=[tracking.ChildRun(f"m{i}", params={"i": i}, metrics={"rmse": i}) for i in (1, 2)],
    )
    from mlflow.tracking import MlflowClient

    client = MlflowClient(store)
    experiment = client.get_experiment_by_name("t-preprocess")
    runs = client.search_runs([experiment.experiment_id])
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parent]
    assert sorted(r.data.tags["mlflow.runName"] for r in children) == ["m1", "m2"]
    assert {r.data.metrics["rmse"] for r in children} == {1.0, 2.0}


def test_series_keep_their_steps(store):
    run_id = tracking.log_run(
        stage="study2",
        rule="curve",
        metrics={"final": 1.0},
        series={"error_m": [(100, 0.5), (200, 0.25), (300, 0.1)]},
    )
    from mlflow.tracking import MlflowClient

    history = MlflowClient(store).get_metric_history(run_id, "error_m")
    assert [(m.step, m.value) for m in sorted(history, key=lambda m: m.step)] == [
        (100, 0.5),
        (200, 0.25),
        (300, 0.1),
    ]
