"""Scores shared by every study: RMSE and Pearson r per elbow DOF, tidy rows, bands.

The ``mean`` RMSE is the source's: scikit-learn's ``mean_squared_error`` averaged over the
two elbow outputs, then the square root, √((MSE(el_x) + MSE(el_y)) / 2). It is never below
the mean of the two per-DOF RMSEs (equal only when they are equal); those stay in the tidy
tables as the ``el_x`` and ``el_y`` rows.
"""

from collections.abc import Mapping

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from synergy_elbow.angles import ELBOW

FloatArray = NDArray[np.float64]


def score(actual_deg: FloatArray, predicted_deg: FloatArray) -> dict[str, float]:
    """RMSE (deg) per elbow DOF and over both (the source's √ of the mean MSE), and Pearson
    r per DOF (numpy corrcoef)."""
    actual = np.asarray(actual_deg, float)
    predicted = np.asarray(predicted_deg, float)
    out: dict[str, float] = {}
    mse = []
    for i, dof in enumerate(ELBOW):
        mse.append(float(np.mean((actual[:, i] - predicted[:, i]) ** 2)))
        out[f"rmse_deg.{dof}"] = float(np.sqrt(mse[-1]))
        out[f"r.{dof}"] = float(np.corrcoef(actual[:, i], predicted[:, i])[0, 1])
    out["rmse_deg.mean"] = float(np.sqrt(np.mean(mse)))
    return out


def movement_rmse_sd(actual_deg: FloatArray, predicted_deg: FloatArray, movement) -> float:
    """SD over movements of each movement's RMSE over both DOFs (the source's error bars):
    how much the error varies from one reach to the next."""
    actual = np.asarray(actual_deg, float)
    predicted = np.asarray(predicted_deg, float)
    movement = np.asarray(movement)
    per = [
        np.sqrt(np.mean((actual[movement == m] - predicted[movement == m]) ** 2))
        for m in np.unique(movement)
    ]
    return float(np.std(per, ddof=1)) if len(per) > 1 else 0.0


def per_target_r(
    table: pd.DataFrame,
    /,
    *,
    actual: str = "{dof}",
    predicted: str = "predicted_{dof}",
    by: tuple[str, ...] = (),
) -> pd.DataFrame:
    """Pearson r of predicted against measured elbow angles per target (and ``by``) and
    DOF, over that target's samples: columns ``*by, target, dof, r``."""
    rows = []
    for key, group in table.groupby([*by, "target"], sort=True):
        key = key if isinstance(key, tuple) else (key,)
        for dof in ELBOW:
            a = group[actual.format(dof=dof)].to_numpy(float)
            b = group[predicted.format(dof=dof)].to_numpy(float)
            r = float(np.corrcoef(a, b)[0, 1]) if len(a) > 2 and a.std() and b.std() else np.nan
            rows.append({**dict(zip([*by, "target"], key, strict=True)), "dof": dof, "r": r})
    return pd.DataFrame(rows)


def mean_rmse_rows(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of a tidy scores table that hold the RMSE over both DOFs."""
    return table[(table["metric"] == "rmse_deg") & (table["dof"] == "mean")]


def tidy_scores(scores: Mapping[str, float], **keys: object) -> pd.DataFrame:
    """One row per DOF and metric: the keys as columns, then dof, metric, value."""
    rows = []
    for name, value in scores.items():
        metric, dof = name.split(".")
        rows.append({**keys, "dof": dof, "metric": metric, "value": float(value)})
    return pd.DataFrame(rows)


def correlation_band(r: float) -> str:
    """SPEC §6 interpretation bands of |r|."""
    a = abs(r)
    if a >= 0.7:
        return "strong"
    if a >= 0.3:
        return "distinct"
    if a >= 0.1:
        return "weak"
    return "none"
