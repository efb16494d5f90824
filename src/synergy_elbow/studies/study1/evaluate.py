"""Study 1 cross-subject transfer: every model on every subject's test set."""

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from synergy_elbow.metrics import score, tidy_scores
from synergy_elbow.studies.study1.data import (
    Methodology,
    add_velocities,
    elbow_decoder,
    sequences,
)
from synergy_elbow.studies.study1.names import INPUT_SETS
from synergy_elbow.train import (
    load_model,
    make_windows,
    predict,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TestSet:
    """A subject's test data ready for any model: inputs per input set, actual degrees."""

    subject: str
    windows: dict[str, np.ndarray]
    actual_deg: np.ndarray
    weights: pd.DataFrame
    scaling: pd.DataFrame


def test_set(
    subject: str,
    test: pd.DataFrame,
    fscale: pd.DataFrame,
    weights: pd.DataFrame,
    *,
    inputs: Sequence[str],
    window: int,
    by: Sequence[str],
    columns: Mapping[str, Sequence[str]] = INPUT_SETS,
) -> TestSet:
    """Normalise a subject's test movements with its own feature scaling (SPEC §6);
    ``columns``: the input sets' columns by name (study 1's Table 2.1 by default)."""
    test = add_velocities(test, by=by)
    windows, actual = {}, None
    for n in inputs:
        seqs = sequences(test, fscale, columns=columns[n], by=by)
        windows[n] = make_windows(seqs.inputs, None, window=window)[0]
        actual = np.concatenate(seqs.elbow_deg)
    return TestSet(subject, windows, actual, weights, fscale)


def generic_space(tests: Sequence[TestSet], leave_out: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A synergy matrix, mean and scaling pooled over every subject but ``leave_out``: the
    element-wise mean of their weights tables (components every one of them has; the
    synergies stage orients each component by the same anatomical reference DOF, so they
    mean the same) and of their feature scalings."""
    others = [t for t in tests if t.subject != leave_out]
    if not others:
        raise ValueError(f"generic protocol: no subject besides {leave_out} to pool")
    weights = (
        pd.concat([t.weights for t in others], ignore_index=True)
        .groupby(["variant", "dof", "component"], sort=False)
        .agg(weight=("weight", "mean"), mean=("mean", "mean"), n=("weight", "size"))
        .reset_index()
    )
    weights = weights[weights["n"] == len(others)].drop(columns="n")
    scaling = (
        pd.concat([t.scaling for t in others], ignore_index=True)
        .groupby("column", sort=False)[["center_deg", "half_range_deg"]]
        .mean()
        .reset_index()
    )
    return weights, scaling


def cross_subject(
    tests: Sequence[TestSet],
    model_files: Mapping[str, Sequence[str | Path]],
    methods: Mapping[str, Methodology],
    *,
    direct_scaling: str = "model",
    protocols: Sequence[str] = ("test",),
) -> pd.DataFrame:
    """Every ordered pair (test subject A, model of subject B): A's inputs into B's model,
    the elbow reconstructed per protocol (a ``protocol`` column):

    * ``test``: with A's own synergy matrix, mean and scaling (SPEC §6); direct estimation
      returns degrees with B's elbow scaling (``direct_scaling="model"``) or A's;
    * ``model``: with B's matrix, mean and scaling (all an amputee would have: the model);
    * ``generic``: with a matrix, mean and scaling pooled over every subject but A
      (:func:`generic_space`).
    """
    by_subject = {t.subject: t for t in tests}
    generic = (
        {t.subject: generic_space(tests, t.subject) for t in tests}
        if ("generic" in protocols)
        else {}
    )
    rows, decoders = [], {}
    for model_subject, files in model_files.items():
        for path in files:
            model, _, extra = load_model(path)
            method = methods[extra["methodology"]]
            own = pd.DataFrame(extra["feature_scaling"])
            for t in tests:
                raw = predict(model, t.windows[extra["inputs"]])
                for protocol in protocols:
                    # whose matrix and scaling decode: the key names them (looked up once)
                    if protocol == "test":
                        weights, scaling, key = t.weights, t.scaling, (t.subject,)
                        if method.variant is None and direct_scaling == "model":
                            scaling, key = own, (t.subject, str(path))
                    elif protocol == "model":
                        weights, scaling = by_subject[model_subject].weights, own
                        key = (str(path),)
                    else:
                        weights, scaling = generic[t.subject]
                        key = (t.subject,)
                    key = (protocol, method.name, *key)
                    if key not in decoders:
                        decoders[key] = elbow_decoder(method, weights=weights, scaling=scaling)
                    degrees = decoders[key](raw)
                    ids = {
                        "test_subject": t.subject,
                        "model_subject": model_subject,
                        "methodology": extra["methodology"],
                        "layers": extra["layers"],
                        "inputs": extra["inputs"],
                        "protocol": protocol,
                    }
                    rows.append(tidy_scores(score(t.actual_deg, degrees), **ids))
    return pd.concat(rows, ignore_index=True)
