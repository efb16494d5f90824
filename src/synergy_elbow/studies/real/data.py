"""The real-people study's data: the database's trials through the importer, the cohort's
movements as trials, the within-subject split and a subject's (or a pool's) synergy space.

A trial is one movement (the database crops each at 3 % of peak finger speed): ``movement``
numbers the subject's trials, ``target`` is the task's number (``names.TASK_CODES``; the
cohort's own target), ``repetition`` the trial.
"""

from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from synergy_elbow.io.mapped import map_table, unit_factor
from synergy_elbow.io.plain import RecordingError
from synergy_elbow.io.resample import resample_angles
from synergy_elbow.io.ue_adl import TrialKey
from synergy_elbow.preprocess import average_movements, fit_scaling
from synergy_elbow.studies.real.names import DATABASE, SESSION, TASK_CODES
from synergy_elbow.studies.real.slices import DesignSlice, ImportRealSlice
from synergy_elbow.synergy import synergy_tables

KEYS = ("protocol", "subject", "session", "movement", "target", "task", "repetition")


def import_trial(frame: pd.DataFrame, /, *, cfg: ImportRealSlice, source: str) -> pd.DataFrame:
    """One database trial: the mapped SPEC columns (``io.mapped``) and the scapula's, in
    degrees, resampled from the database's rate to the pipeline's (``io.resample``, as the
    importer resamples a mapped CSV); ``time_s`` from 0. ``source`` names it in errors."""
    column_map = {k: v.model_dump() for k, v in cfg.column_map.items()}
    angles = map_table(source, frame, column_map=column_map, angle_unit=cfg.angle_unit)
    factor = unit_factor(source, cfg.angle_unit)
    for name, column in cfg.scapula.items():
        if column not in frame.columns:
            raise RecordingError(f"{source}: no column {column!r} (real.scapula.{name})")
        angles[name] = frame[column].to_numpy(float) * factor
    method = "linear" if cfg.resample == "slerp" else cfg.resample
    return resample_angles(angles, fs_in_hz=cfg.source_fs_hz, fs_out_hz=cfg.fs_hz, method=method)


def import_subject(
    trials: Mapping[TrialKey, pd.DataFrame], subject: str, /, *, cfg: ImportRealSlice, source: str
) -> pd.DataFrame:
    """Every trial of one database subject as one table (``real_movements``)."""
    keys = sorted(k for k in trials if k[0] == subject)
    if not keys:
        raise RecordingError(f"{source}: no trials of subject {subject!r}")
    parts = []
    for movement, (_, task, trial) in enumerate(keys):
        where = f"{source} ({subject} task {task} trial {trial})"
        part = import_trial(trials[(subject, task, trial)], cfg=cfg, source=where)
        values = (DATABASE, subject, SESSION, movement, TASK_CODES[task], task, trial)
        ids = dict(zip(KEYS, values, strict=True))
        parts.append(with_keys(part, ids))
    return pd.concat(parts, ignore_index=True)


def with_keys(part: pd.DataFrame, ids: Mapping[str, object]) -> pd.DataFrame:
    """A movement's samples with its keys, ``sample`` and ``onset_s`` (0: cropped)."""
    out = part.copy()
    for i, (key, value) in enumerate(ids.items()):
        out.insert(i, key, value)
    out.insert(len(ids), "sample", np.arange(len(out), dtype=np.int64))
    out["onset_s"] = 0.0
    return out.astype({"movement": "int64", "target": "int64", "repetition": "int64"})


def cohort_trials(movements: pd.DataFrame, /, *, trials: Iterable[int]) -> pd.DataFrame:
    """A synthetic subject's movements of the kept repetitions as trials (task = target)."""
    kept = movements[movements["repetition"].isin(list(trials))].copy()
    kept["task"] = kept["target"].astype("int64").astype(str)
    kept = kept.astype({"target": "int64", "repetition": "int64"})
    head = [c for c in KEYS if c in kept.columns]
    return kept[head + [c for c in kept.columns if c not in head]].reset_index(drop=True)


def select_tasks(movements: pd.DataFrame, tasks: Sequence[str]) -> pd.DataFrame:
    """The movements of a task set (an empty set: all)."""
    return movements if not tasks else movements[movements["task"].isin(list(tasks))]


def split_trials(
    movements: pd.DataFrame, /, *, train: Iterable[int], test: Iterable[int]
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Within-subject split by trial: training trials, test trials."""
    rep = movements["repetition"]
    return movements[rep.isin(list(train))], movements[rep.isin(list(test))]


def first_trials(train: pd.DataFrame, /, *, n: int) -> pd.DataFrame:
    """The first ``n`` training trials of each task (study 3's G-Model data)."""
    first = sorted(train["repetition"].unique())[:n]
    return train[train["repetition"].isin(first)]


def scaling(train: pd.DataFrame, /, *, columns: Sequence[str], subject: str) -> pd.DataFrame:
    """The [-1, 1] scaling (SPEC §4) of every used column over the training trials."""
    out = fit_scaling(train, columns=list(columns))
    out.insert(0, "subject", subject)
    out.insert(0, "protocol", str(train["protocol"].iloc[0]))
    return out


def synergy_weights(averages: pd.DataFrame, scale: pd.DataFrame, /, *, cfg: DesignSlice):
    """Every synergy variant's weights table (SPEC §5) of training averages."""
    parts = []
    for variant, dofs in cfg.variants.items():
        fit = synergy_tables(
            averages,
            scale,
            dofs=dofs,
            variance_threshold=cfg.variance_threshold,
            sign_reference=cfg.sign_reference.get(variant, ()),
        )
        parts.append(fit.tables["weights"].assign(variant=variant))
    keys = scale[["protocol", "subject"]].iloc[0]
    return pd.concat(parts, ignore_index=True).assign(**keys.to_dict())


def columns_of(cfg: DesignSlice) -> list[str]:
    """Every column the models read or predict: the synergy DOFs and the inputs."""
    used = [d for dofs in cfg.variants.values() for d in dofs]
    used += [c for cols in cfg.input_sets.values() for c in cols]
    return list(dict.fromkeys(used))


def subject_space(train: pd.DataFrame, /, *, cfg: DesignSlice, subject: str):
    """A subject's scaling (training trials) and synergies (their per-task averages)."""
    scale = scaling(train, columns=columns_of(cfg), subject=subject)
    averages = average_movements(train, n_samples=cfg.n_samples)
    return scale, synergy_weights(averages, scale, cfg=cfg)


def pooled_space(trains: Mapping[str, pd.DataFrame], /, *, cfg: DesignSlice, name: str):
    """The generalised space (SPEC §9, study 3's): one scaling over every subject's training
    trials, synergies of their per-task averages pooled as distinct targets."""
    from synergy_elbow.studies.study3.data import pool_averages

    pool = pd.concat(list(trains.values()), ignore_index=True)
    scale = scaling(pool, columns=columns_of(cfg), subject=name)
    averages = pool_averages(
        [average_movements(t, n_samples=cfg.n_samples) for t in trains.values()]
    )
    return scale, synergy_weights(averages, scale, cfg=cfg)
