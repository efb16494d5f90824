"""MLflow mirror of the results: one run per computing rule.

Results on disk are the truth; MLflow mirrors them. The Snakefile sets the tracking URI and
the invocation tag through environment variables (so they never enter a rule's params and
never trigger re-runs) and creates the store and experiments once, serially, before any job
starts: MLflow's first schema migration is not safe under concurrent processes.
"""

import logging
import os
import time
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

log = logging.getLogger(__name__)

ENV_URI = "MLFLOW_TRACKING_URI"
ENV_PREFIX = "SYNERGY_ELBOW_MLFLOW_PREFIX"
ENV_ENABLED = "SYNERGY_ELBOW_MLFLOW_ENABLED"
ENV_INVOCATION = "SYNERGY_ELBOW_INVOCATION"
STAGES = ("data", "preprocess", "synergies", "study1", "study2", "study3")
# What each experiment holds, shown as its description in the dashboard.
DESCRIPTIONS = {
    "data": "Stage data: the synthetic cohort's recordings (or a folder's) and the cohort "
    "sanity report (SPEC §2-§3).",
    "preprocess": "Stage preprocess: checks, the 10 Hz Butterworth filter, segmentation and "
    "the per-target averages of every recording (SPEC §4).",
    "synergies": "Stage synergies: per-subject kinematic synergies by PCA (SPEC §5).",
    "study1": "Study 1: the synergy-space LSTM grid, its cross-subject transfer and "
    "statistics (SPEC §6). Nested runs: one per trained model.",
    "study2": "Study 2: SAC on the MuJoCo arm, DRL-Data and the CNN-LSTM scenarios A and B "
    "(SPEC §7).",
    "study3": "Study 3: P-, G- and G-AVG CNN-LSTMs on 3D reaching, the amputee validation, "
    "the export, the live path and the closed-loop virtual amputee (SPEC §8).",
}
# MLflow 3's UI opens an experiment by its kind: without the tag it guesses "GenAI" and
# shows the trace onboarding page instead of the runs.
EXPERIMENT_TAGS = {"mlflow.experimentKind": "custom_model_development"}

T = TypeVar("T")


def default_uri(root: str | os.PathLike) -> str:
    """The default local store: an absolute sqlite URI under ``<root>/results/mlflow``."""
    db = Path(root).resolve() / "results" / "mlflow" / "mlflow.db"
    return f"sqlite:///{db}"


def artifact_root(uri: str) -> str | None:
    """Artifact folder beside a sqlite store (``None`` for a server, which has its own)."""
    if not uri.startswith("sqlite:///"):
        return None
    return (Path(uri.removeprefix("sqlite:///")).parent / "artifacts").as_uri()


def configure_environment(
    mlflow_cfg: Mapping[str, Any], root: str | os.PathLike, *, invocation: str | None = None
) -> str:
    """Export the tracking settings for this process and the jobs it starts; return the URI."""
    uri = mlflow_cfg.get("tracking_uri") or default_uri(root)
    os.environ[ENV_URI] = uri
    os.environ[ENV_PREFIX] = mlflow_cfg.get("experiment_prefix", "synergy-elbow")
    os.environ[ENV_ENABLED] = "1" if mlflow_cfg.get("enabled", True) else "0"
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    os.environ.setdefault(
        ENV_INVOCATION, invocation or time.strftime("%Y%m%dT%H%M%S-") + uuid.uuid4().hex[:8]
    )
    return uri


def enabled() -> bool:
    return os.environ.get(ENV_ENABLED, "1") == "1" and ENV_URI in os.environ


def experiment_name(stage: str) -> str:
    return f"{os.environ.get(ENV_PREFIX, 'synergy-elbow')}-{stage}"


def _retry(action: Callable[[], T], what: str, attempts: int = 8) -> T:
    """Retry an MLflow call that lost a race for the sqlite lock."""
    for attempt in range(attempts):
        try:
            return action()
        except Exception as err:  # MLflow wraps sqlite errors in several exception types
            if "locked" not in str(err).lower() or attempt == attempts - 1:
                raise
            time.sleep(0.2 * 2**attempt)
            log.warning("MLflow %s: database locked, retry %d", what, attempt + 1)
    raise AssertionError("unreachable")


def _client():
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=os.environ[ENV_URI])


def init_store(stages: Iterable[str] = STAGES) -> None:
    """Create the store and the experiments, serially (call once before jobs start); every
    experiment is marked a model-training one and described."""
    if not enabled():
        return
    uri = os.environ[ENV_URI]
    if uri.startswith("sqlite:///"):
        Path(uri.removeprefix("sqlite:///")).parent.mkdir(parents=True, exist_ok=True)
    client = _client()
    root = artifact_root(uri)
    for stage in stages:
        name = experiment_name(stage)
        tags = {**EXPERIMENT_TAGS, "mlflow.note.content": DESCRIPTIONS.get(stage, stage)}
        experiment = client.get_experiment_by_name(name)
        if experiment is None:
            location = f"{root}/{name}" if root else None
            client.create_experiment(name, artifact_location=location, tags=tags)
            continue
        for key, value in tags.items():
            if experiment.tags.get(key) != value:
                client.set_experiment_tag(experiment.experiment_id, key, value)


def _flatten(params: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    flat: dict[str, str] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = str(value)[:6000]
    return flat


@dataclass(frozen=True)
class ChildRun:
    """A run nested under a rule's run (e.g. one trained model of a grid job)."""

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)
    metrics: Mapping[str, float] = field(default_factory=dict)
    tags: Mapping[str, Any] = field(default_factory=dict)
    artifacts: Sequence[str | os.PathLike] = ()


def process_start_ms() -> int:
    """When this process (the job) started, in ms since the epoch: from ``/proc`` on Linux,
    else when this module was imported."""
    try:
        with open("/proc/self/stat") as fh:
            ticks = int(fh.read().rsplit(")", 1)[1].split()[19])  # field 22, starttime
        with open("/proc/stat") as fh:
            boot = next(int(line.split()[1]) for line in fh if line.startswith("btime "))
        return int((boot + ticks / os.sysconf("SC_CLK_TCK")) * 1000)
    except (OSError, ValueError, IndexError, StopIteration):
        return _IMPORTED_MS


_IMPORTED_MS = int(time.time() * 1000)


def _fill_run(
    client, run_id: str, run_name: str, params, metrics, artifacts, series=None, status="FINISHED"
) -> None:
    from mlflow.entities import Metric, Param, RunTag

    now = int(time.time() * 1000)
    batch_metrics = [Metric(k, float(v), now, 0) for k, v in (metrics or {}).items()]
    for key, points in (series or {}).items():
        batch_metrics += [Metric(key, float(v), now, int(step)) for step, v in points]
    batch_params = [Param(k, v) for k, v in _flatten(params or {}).items()]
    for start in range(0, max(len(batch_params), len(batch_metrics), 1), 100):
        _retry(
            lambda s=start: client.log_batch(
                run_id,
                metrics=batch_metrics[s : s + 100],
                params=batch_params[s : s + 100],
                tags=[RunTag("mlflow.runName", run_name)] if s == 0 else [],
            ),
            "log_batch",
        )
    for path in artifacts:
        client.log_artifact(run_id, str(path))
    end = int(time.time() * 1000)
    _retry(lambda: client.set_terminated(run_id, status, end_time=end), "set_terminated")


def log_run(
    *,
    stage: str,
    rule: str,
    wildcards: Mapping[str, Any] | None = None,
    params: Mapping[str, Any] | None = None,
    metrics: Mapping[str, float] | None = None,
    artifacts: Iterable[str | os.PathLike] = (),
    children: Iterable[ChildRun] = (),
    series: Mapping[str, Iterable[tuple[int, float]]] | None = None,
) -> str | None:
    """Log one finished run for a rule, with optional nested child runs; return its id
    (``None`` when tracking is off). ``series``: metrics with a history, name -> (step,
    value) pairs (a learning curve)."""
    if not enabled():
        return None
    client = _client()
    wildcards = dict(wildcards or {})
    experiment = _retry(lambda: client.get_experiment_by_name(experiment_name(stage)), "lookup")
    if experiment is None:
        init_store([stage])
        experiment = client.get_experiment_by_name(experiment_name(stage))
    tags = {"rule": rule, "stage": stage, "invocation": os.environ.get(ENV_INVOCATION, "")}
    tags.update({f"wildcard.{k}": str(v) for k, v in wildcards.items()})
    run_name = "-".join([rule, *(str(v) for v in wildcards.values())])
    start = process_start_ms()
    run = _retry(
        lambda: client.create_run(
            experiment.experiment_id, run_name=run_name, tags=tags, start_time=start
        ),
        "create_run",
    )
    run_id = run.info.run_id
    for child in children:
        child_tags = {**tags, **{k: str(v) for k, v in child.tags.items()}}
        child_tags["mlflow.parentRunId"] = run_id
        created = _retry(
            lambda t=child_tags, c=child: client.create_run(
                experiment.experiment_id, run_name=c.name, tags=t
            ),
            "create_run",
        )
        _fill_run(
            client, created.info.run_id, child.name, child.params, child.metrics, child.artifacts
        )
    _fill_run(client, run_id, run_name, params, metrics, artifacts, series)
    return run_id


def log_failure(
    *, stage: str, rule: str, wildcards: Mapping[str, Any] | None, error: BaseException
) -> str | None:
    """Record a failed job as a FAILED run: the error as the ``error`` tag and the
    traceback as an artifact, the job's real start and end times (never raises: the job's
    own error is the one that matters)."""
    if not enabled():
        return None
    import tempfile
    import traceback

    try:
        client = _client()
        experiment = client.get_experiment_by_name(experiment_name(stage))
        if experiment is None:
            init_store([stage])
            experiment = client.get_experiment_by_name(experiment_name(stage))
        wildcards = dict(wildcards or {})
        message = f"{type(error).__name__}: {error}"
        tags = {
            "rule": rule,
            "stage": stage,
            "invocation": os.environ.get(ENV_INVOCATION, ""),
            "error": message[:5000],
            **{f"wildcard.{k}": str(v) for k, v in wildcards.items()},
        }
        run_name = "-".join([rule, *(str(v) for v in wildcards.values())])
        run = _retry(
            lambda: client.create_run(
                experiment.experiment_id,
                run_name=run_name,
                tags=tags,
                start_time=process_start_ms(),
            ),
            "create_run",
        )
        with tempfile.TemporaryDirectory() as tmp:
            text = "".join(traceback.format_exception(error))
            path = Path(tmp) / "error.txt"
            path.write_text(text)
            _fill_run(client, run.info.run_id, run_name, {}, {}, [path], status="FAILED")
        return run.info.run_id
    except Exception as err:  # the dashboard is a mirror: never mask the job's error
        log.warning("MLflow: could not record the failure of %s (%s)", rule, err)
        return None


def run_script(main: Callable[[Any], None], smk: Any) -> None:
    """Run a rule script's ``main(snakemake)``; a failure is mirrored as a FAILED run (stage
    from the rule's log path ``results/logs/<stage>/...``) and then raised as it was."""
    try:
        main(smk)
    except BaseException as err:
        parts = Path(smk.log[0]).parts if smk.log else ()
        stage = parts[parts.index("logs") + 1] if "logs" in parts[:-1] else "data"
        wildcards = {k: v for k, v in smk.wildcards.items()}
        log_failure(stage=stage, rule=smk.rule, wildcards=wildcards, error=err)
        raise
