"""The real-people study (issue 27 item 4): study 1's comparison and study 3's generic model,
on a cohort's trials, through study 1's own trainer and transfer code.

* ``train_personal``: a subject's own models per task set, trained on its training trials
  and scored on its test trials (within-subject);
* ``cross_subject_real``: every subject's inputs into every subject's models, under study
  1's calibrations (``test``, ``model``, ``generic``);
* ``train_generic``: the models of every other subject's first training trials in their
  generalised synergy space, scored on the left-out subject's test trials.
"""

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import pandas as pd

from synergy_elbow.metrics import mean_rmse_rows
from synergy_elbow.studies.real.data import (
    first_trials,
    pooled_space,
    select_tasks,
    split_trials,
    subject_space,
)
from synergy_elbow.studies.real.names import model_stem
from synergy_elbow.studies.real.slices import CrossRealSlice, DesignSlice, GenericRealSlice
from synergy_elbow.studies.study1.data import methodologies
from synergy_elbow.studies.study1.evaluate import cross_subject, test_set
from synergy_elbow.studies.study1.train import GridSpec, train_subject_grid
from synergy_elbow.train import TrainConfig

ModelPath = Callable[[str], str | Path]


def grid(cfg: DesignSlice) -> GridSpec:
    """Study 1's grid at one depth over the cohort's input sets."""
    inputs = list(cfg.input_sets)
    return GridSpec(
        methods=methodologies(cfg.methodologies),
        layers=[cfg.layers],
        inputs=inputs,
        window=cfg.window,
        model=cfg.lstm.model_dump(),
        train=TrainConfig(**cfg.training.model_dump(), seed=0),
        trace=(cfg.layers, inputs[0]),
        columns={k: tuple(v) for k, v in cfg.input_sets.items()},
        stride=cfg.train_stride,
        batched=cfg.grid_training == "batched",
    )


def _tagged(tables: Mapping[str, pd.DataFrame], tasks: str, cohort: str) -> dict:
    keep = ("metrics", "feature_scaling")
    return {k: tables[k].assign(cohort=cohort, tasks=tasks) for k in keep}


def _collect(parts: list[dict]) -> dict[str, pd.DataFrame]:
    return {k: pd.concat([p[k] for p in parts], ignore_index=True) for k in parts[0]}


def train_personal(
    movements: pd.DataFrame,
    /,
    *,
    cfg: DesignSlice,
    subject: str,
    seed: int,
    model_path: ModelPath,
) -> dict[str, pd.DataFrame]:
    """A subject's models per task set: ``metrics`` (test trials), ``feature_scaling`` and
    ``weights`` (its own synergies), each with ``cohort`` and ``tasks`` columns."""
    cohort, parts = str(movements["protocol"].iloc[0]), []
    for tasks, codes in cfg.task_sets.items():
        train, test = split_trials(
            select_tasks(movements, codes), train=cfg.train_trials, test=cfg.test_trials
        )
        scale, weights = subject_space(train, cfg=cfg, subject=subject)
        tables = train_subject_grid(
            train,
            test,
            scale,
            weights,
            grid(cfg),
            subject=subject,
            seed=seed,
            by_train=["movement"],
            by_test=["movement"],
            model_path=lambda stem, t=tasks: model_path(f"{t}_{stem}"),
        )
        part = _tagged(tables, tasks, cohort)
        part["weights"] = weights.assign(cohort=cohort, tasks=tasks)
        parts.append(part)
    return _collect(parts)


def train_generic(
    movements: Mapping[str, pd.DataFrame],
    /,
    *,
    cfg: GenericRealSlice,
    leave_out: str,
    seed: int,
    model_path: ModelPath,
) -> dict[str, pd.DataFrame]:
    """The generic models without ``leave_out`` (study 3's G-Model: the first training
    trials of every other subject, their generalised synergy space and scaling), scored on
    ``leave_out``'s test trials; ``metrics`` and ``feature_scaling`` per task set."""
    if leave_out not in movements or len(movements) < 2:
        raise ValueError(f"generic models: {leave_out} and another subject are needed")
    cohort, parts = str(movements[leave_out]["protocol"].iloc[0]), []
    for tasks, codes in cfg.task_sets.items():
        splits = {
            s: split_trials(select_tasks(m, codes), train=cfg.train_trials, test=cfg.test_trials)
            for s, m in movements.items()
        }
        trains = {s: tr for s, (tr, _) in splits.items() if s != leave_out}
        scale, weights = pooled_space(trains, cfg=cfg, name=f"generic-{leave_out}")
        data = pd.concat(
            [first_trials(t, n=cfg.repetitions) for t in trains.values()], ignore_index=True
        )
        tables = train_subject_grid(
            data,
            splits[leave_out][1],
            scale,
            weights,
            grid(cfg),
            subject=leave_out,
            seed=seed,
            by_train=["subject", "movement"],
            by_test=["movement"],
            model_path=lambda stem, t=tasks: model_path(f"{t}_{stem}"),
        )
        parts.append(_tagged(tables, tasks, cohort))
    return _collect(parts)


def cross_subject_real(
    movements: Mapping[str, pd.DataFrame],
    feature_scaling: Mapping[str, pd.DataFrame],
    weights: Mapping[str, pd.DataFrame],
    model_files: Mapping[str, list[str]],
    /,
    *,
    cfg: CrossRealSlice,
) -> pd.DataFrame:
    """Study 1's transfer per task set: every subject's test trials into every subject's
    models, the elbow reconstructed under each calibration (``protocol`` column)."""
    methods = methodologies(cfg.methodologies)
    columns = {k: tuple(v) for k, v in cfg.input_sets.items()}
    parts = []
    for tasks, codes in cfg.task_sets.items():
        tests = []
        for s in cfg.subjects:
            test = split_trials(select_tasks(movements[s], codes), train=[], test=cfg.test_trials)[
                1
            ]
            fs, w = feature_scaling[s], weights[s]
            tests.append(
                test_set(
                    s,
                    test,
                    fs[fs["tasks"] == tasks].drop(columns=["tasks", "cohort"]),
                    w[w["tasks"] == tasks].drop(columns=["tasks", "cohort"]),
                    inputs=list(columns),
                    window=cfg.window,
                    by=["movement"],
                    columns=columns,
                )
            )
        stems = {model_stem(tasks, m, cfg.layers, i) for m in methods for i in columns}
        files = {s: [f for f in model_files[s] if Path(f).stem in stems] for s in cfg.subjects}
        table = cross_subject(
            tests,
            files,
            methods,
            direct_scaling=cfg.direct_scaling,
            protocols=cfg.calibrations,
        )
        parts.append(table.assign(tasks=tasks))
    cohort = str(next(iter(movements.values()))["protocol"].iloc[0])
    return pd.concat(parts, ignore_index=True).assign(cohort=cohort)


def rmse_means(table: pd.DataFrame, by: Sequence[str]) -> dict[str, float]:
    """Mean RMSE (deg) per combination of ``by``, keyed ``rmse_deg.<values>`` (MLflow)."""
    rmse = mean_rmse_rows(table).groupby(list(by))["value"].mean()
    keys = [k if isinstance(k, tuple) else (k,) for k in rmse.index]
    return {"rmse_deg." + ".".join(map(str, k)): float(v) for k, v in zip(keys, rmse, strict=True)}
