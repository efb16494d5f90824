"""Study 2 (SPEC §7): CNN-LSTM elbow models, DRL-Data and data augmentation.

Every model maps a window of shoulder angles to the two elbow angles; it carries its own
[-1, 1] scaling, fitted on its training data, in the model file (the ``extra`` of
``train.save_model``, in the layout ``realtime.export`` reads). Models are named

- ``DRL``: DRL-Data only (the averaged rollout movements);
- ``HumanAvg_<S>``: leave-one-subject-out, the other subjects' averaged movements;
- ``Sparse_<S>``: subject S, one repetition towards the Human-Sparse targets;
- ``Hybrid_<S>``: the same plus one DRL repetition towards the DRL targets.

Scenario A tests ``DRL`` and ``HumanAvg_<S>`` on S; scenario B tests ``Sparse_<S>`` and
``Hybrid_<S>`` on every other subject. Decisions are in ``docs/study2.md``.
"""

import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from torch import nn

from synergy_elbow.kinematics import ELBOW, SHOULDER, ArmSegments, fingertip
from synergy_elbow.models import ModelSpec
from synergy_elbow.preprocess import apply_scaling, fit_scaling, invert_scaling
from synergy_elbow.study1 import score, tidy_scores
from synergy_elbow.study2_grid import DRL, KINDS, SCENARIO, evaluated_on, model_names, parse_model
from synergy_elbow.train import TrainConfig, TrainResult, fit_model, make_windows, predict

log = logging.getLogger(__name__)
__all__ = ["DRL", "KINDS", "SCENARIO", "evaluated_on", "model_names", "parse_model"]

Progress = Callable[[int, float, float], None]


# --- training data ---------------------------------------------------------------------------


def across_subject_mean(averages: pd.DataFrame, /, *, columns: Sequence[str]) -> pd.DataFrame:
    """The across-subject average movement per target (time-normalised samples align)."""
    counts = averages.groupby("target")["subject"].nunique()
    if counts.nunique() != 1:
        raise ValueError(f"across_subject_mean: targets not shared by all subjects: {counts}")
    return averages.groupby(["target", "sample"], as_index=False)[list(columns)].mean()


def pick_repetition(
    movements: pd.DataFrame, /, *, targets: Sequence[int], repetition: int
) -> pd.DataFrame:
    """The ``repetition``-th movement (1-based, in recording order) towards each target."""
    first = movements.groupby("movement", sort=True)["target"].first().dropna()
    chosen = []
    for target in targets:
        ids = first.index[first == target]
        if len(ids) < repetition:
            raise ValueError(
                f"pick_repetition: {len(ids)} movements towards target {target}, "
                f"repetition {repetition} asked"
            )
        chosen.append(ids[repetition - 1])
    return movements[movements["movement"].isin(chosen)]


def split_sequences(table: pd.DataFrame, /, *, by: str) -> list[pd.DataFrame]:
    """One frame per sequence (movement or target), in order."""
    return [g for _, g in table.groupby(by, sort=True)]


def training_data(
    kind: str,
    /,
    *,
    columns: Sequence[str],
    averages: pd.DataFrame | None = None,
    movements: pd.DataFrame | None = None,
    drl_movements: pd.DataFrame | None = None,
    human_avg: str = "mean",
    scenario_b: Mapping[str, Any] | None = None,
) -> list[pd.DataFrame]:
    """The training sequences of one model kind (degrees, the ``columns`` kept).

    ``averages``: the DRL averages (``DRL``) or the other subjects' averages
    (``HumanAvg``); ``movements``: the subject's training movements (``Sparse``,
    ``Hybrid``); ``drl_movements``: the DRL rollout's movements (``Hybrid``).
    """
    keep = list(columns)
    if kind in ("DRL", "HumanAvg"):
        if averages is None:
            raise ValueError(f"training_data: {kind} needs averages")
        if kind == "HumanAvg" and human_avg == "mean":
            mean = across_subject_mean(averages, columns=keep)
            return [g[keep] for g in split_sequences(mean, by="target")]
        by = ["subject", "target"] if kind == "HumanAvg" else ["target"]
        return [g[keep] for _, g in averages.groupby(by, sort=True)]
    b = dict(scenario_b or {})
    if movements is None:
        raise ValueError(f"training_data: {kind} needs the subject's movements")
    own = pick_repetition(movements, targets=b["human_targets"], repetition=b["repetition"])
    sequences = [g[keep] for g in split_sequences(own, by="movement")]
    if kind == "Hybrid":
        if drl_movements is None:
            raise ValueError("training_data: Hybrid needs the DRL movements")
        drl = pick_repetition(drl_movements, targets=b["drl_targets"], repetition=b["repetition"])
        sequences += [g[keep] for g in split_sequences(drl, by="movement")]
    return sequences


# --- fitting and prediction ------------------------------------------------------------------


@dataclass(frozen=True)
class FittedModel:
    model: nn.Module
    spec: ModelSpec
    extra: dict[str, Any]
    result: TrainResult
    n_windows: int


def _scaling_frame(extra: Mapping[str, Any]) -> pd.DataFrame:
    return pd.DataFrame(extra["feature_scaling"])


def _windows(
    sequences: Sequence[pd.DataFrame], scaling: pd.DataFrame, inputs: Sequence[str], window: int
):
    scaled = [apply_scaling(s, scaling) for s in sequences]
    x = [s[list(inputs)].to_numpy(float) for s in scaled]
    has_elbow = all(c in sequences[0].columns for c in ELBOW)
    y = [s[list(ELBOW)].to_numpy(float) for s in scaled] if has_elbow else None
    return make_windows(x, y, window=window)


def fit_elbow_model(
    sequences: Sequence[pd.DataFrame],
    /,
    *,
    inputs: Sequence[str],
    window: int,
    network: Mapping[str, Any],
    training: Mapping[str, Any],
    seed: int,
    progress: Progress | None = None,
) -> FittedModel:
    """Train a CNN-LSTM inputs -> elbow angles on the given sequences (degrees).

    The scaling of every input and both elbow angles is fitted on the training sequences and
    stored in ``extra`` (``realtime_extra`` layout) with the model's data size.
    """
    from synergy_elbow.realtime.export import realtime_extra

    columns = [*inputs, *ELBOW]
    scaling = fit_scaling(pd.concat(list(sequences), ignore_index=True), columns=columns)
    X, Y, index = _windows(sequences, scaling, inputs, window)
    spec = ModelSpec("cnn_lstm", len(inputs), len(ELBOW), **dict(network))
    cfg = TrainConfig(**dict(training), seed=seed)
    result = fit_model(spec, X, Y, cfg, index=index, progress=progress)
    extra = realtime_extra(inputs, scaling, outputs=ELBOW, window=window)
    extra |= {"n_windows": len(X), "n_sequences": len(sequences)}
    return FittedModel(result.model, spec, extra, result, len(X))


def predict_elbow(
    model: nn.Module, extra: Mapping[str, Any], movements: pd.DataFrame, /
) -> pd.DataFrame:
    """``movements`` with ``predicted_el_x`` and ``predicted_el_y`` (degrees) per sample.

    Windows never cross movements; the first frames of each are padded as in training.
    """
    scaling = _scaling_frame(extra)
    inputs = list(extra["columns"])
    sequences = split_sequences(movements, by="movement")
    X, _, _ = _windows(
        [s.drop(columns=list(ELBOW), errors="ignore") for s in sequences],
        scaling[scaling["column"].isin(inputs)],
        inputs,
        int(extra["window"]),
    )
    out = invert_scaling(predict(model, X), scaling, columns=list(ELBOW))
    frame = pd.concat(sequences)
    for i, dof in enumerate(ELBOW):
        frame[f"predicted_{dof}"] = out[:, i]
    return frame


def score_predictions(predicted: pd.DataFrame, /, **keys: object) -> pd.DataFrame:
    """Tidy RMSE (deg, per DOF and mean) and Pearson r over all samples of ``predicted``."""
    actual = predicted[list(ELBOW)].to_numpy(float)
    guess = predicted[[f"predicted_{d}" for d in ELBOW]].to_numpy(float)
    return tidy_scores(score(actual, guess), **keys)


# --- target reaching -------------------------------------------------------------------------


def reach_errors(predicted: pd.DataFrame, segments: ArmSegments, /) -> pd.DataFrame:
    """Per movement, the fingertip error at the end of the reach, m.

    One arm model for everyone: the fingertip of the measured shoulder with the predicted
    elbow against the fingertip of the measured shoulder and elbow (the target the subject
    touched), at the reach end, the sample where the measured fingertip is farthest from
    where the movement started. The wrist is straight (not recorded).
    """
    rows = []
    for movement, g in predicted.groupby("movement", sort=True):
        measured = {c: g[c].to_numpy(float) for c in (*SHOULDER, *ELBOW)}
        guessed = measured | {d: g[f"predicted_{d}"].to_numpy(float) for d in ELBOW}
        tip, tip_p = fingertip(measured, segments), fingertip(guessed, segments)
        end = int(np.argmax(np.linalg.norm(tip - tip[0], axis=1)))
        rows.append(
            {
                "movement": int(movement),
                "target": int(g["target"].iloc[0]),
                "reach_error_m": float(np.linalg.norm(tip_p[end] - tip[end])),
            }
        )
    return pd.DataFrame(rows)


# --- similarity of the DRL data to the humans ------------------------------------------------


def similarity(
    averages: pd.DataFrame, /, *, reference: Sequence[str], columns: Sequence[str]
) -> pd.DataFrame:
    """Pearson r of each subject's average curve per target and DOF against the
    across-subject average of the ``reference`` subjects (SPEC §7, Fig 3.6).

    A reference subject is compared with the average of the *other* reference subjects
    (leave one out), so that no curve is correlated with an average that contains it; a
    subject outside the reference (DRL) with the average of all of them.
    """
    rows = []
    for subject, own in averages.groupby("subject", sort=True):
        others = [s for s in reference if s != subject] or list(reference)
        grand = across_subject_mean(averages[averages["subject"].isin(others)], columns=columns)
        grand = grand.set_index(["target", "sample"])
        for target, g in own.groupby("target", sort=True):
            ref = grand.loc[target].loc[g["sample"]]
            for dof in columns:
                r = np.corrcoef(g[dof].to_numpy(float), ref[dof].to_numpy(float))[0, 1]
                rows.append({"subject": subject, "target": int(target), "dof": dof, "r": float(r)})
    return pd.DataFrame(rows)


def reach_arm() -> ArmSegments:
    """The one arm model of the target-reaching error: the DRL arm's (docs/study2.md)."""
    from synergy_elbow.drl.arm import build_arm

    return build_arm().segments
