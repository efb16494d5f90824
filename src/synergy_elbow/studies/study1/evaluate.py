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
    sequences,
    to_elbow_deg,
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
    windows: dict[int, np.ndarray]
    actual_deg: np.ndarray
    weights: pd.DataFrame
    scaling: pd.DataFrame


def test_set(
    subject: str,
    test: pd.DataFrame,
    fscale: pd.DataFrame,
    weights: pd.DataFrame,
    *,
    inputs: Sequence[int],
    window: int,
    by: Sequence[str],
) -> TestSet:
    """Normalise a subject's test movements with its own feature scaling (SPEC §6)."""
    test = add_velocities(test, by=by)
    windows, actual = {}, None
    for n in inputs:
        seqs = sequences(test, fscale, inputs=INPUT_SETS[n], by=by)
        windows[n] = make_windows(seqs.inputs, None, window=window)[0]
        actual = np.concatenate(seqs.elbow_deg)
    return TestSet(subject, windows, actual, weights, fscale)


def cross_subject(
    tests: Sequence[TestSet],
    model_files: Mapping[str, Sequence[str | Path]],
    methods: Mapping[str, Methodology],
    *,
    direct_scaling: str = "model",
) -> pd.DataFrame:
    """Every ordered pair (test subject A, model of subject B): A's inputs into B's model.

    Synergy methodologies reconstruct with A's own synergy matrix and scaling (SPEC §6);
    direct estimation returns degrees with the model's own (B's) elbow scaling by default
    (``direct_scaling="model"``), or A's (``"test_subject"``).
    """
    rows = []
    for model_subject, files in model_files.items():
        for path in files:
            model, _, extra = load_model(path)
            method = methods[extra["methodology"]]
            own = pd.DataFrame(extra["feature_scaling"])
            for t in tests:
                raw = predict(model, t.windows[extra["inputs"]])
                scaling = (
                    own if (method.variant is None and direct_scaling == "model") else (t.scaling)
                )
                degrees = to_elbow_deg(raw, method, weights=t.weights, scaling=scaling)
                ids = {
                    "test_subject": t.subject,
                    "model_subject": model_subject,
                    "methodology": extra["methodology"],
                    "layers": extra["layers"],
                    "inputs": extra["inputs"],
                }
                rows.append(tidy_scores(score(t.actual_deg, degrees), **ids))
    return pd.concat(rows, ignore_index=True)
