"""The scores every table is made of: the RMSE over both elbow DOFs is the source's."""

import numpy as np
import pytest
from sklearn.metrics import mean_squared_error

from synergy_elbow.metrics import score


def test_mean_rmse_is_the_root_of_sklearns_output_averaged_mse():
    rng = np.random.default_rng(3)
    actual = rng.normal(size=(500, 2)) * [20.0, 40.0]
    predicted = actual + rng.normal(size=(500, 2)) * [2.0, 8.0]  # unequal errors per DOF
    s = score(actual, predicted)
    assert s["rmse_deg.mean"] == pytest.approx(np.sqrt(mean_squared_error(actual, predicted)))
    per_dof = np.sqrt(mean_squared_error(actual, predicted, multioutput="raw_values"))
    assert [s["rmse_deg.el_x"], s["rmse_deg.el_y"]] == pytest.approx(per_dof)
    assert s["rmse_deg.mean"] > per_dof.mean()  # above the mean of the per-DOF RMSEs


def test_equal_errors_give_the_same_mean_either_way():
    actual = np.zeros((4, 2))
    predicted = np.array([[3.0, -3.0], [-3.0, 3.0], [3.0, 3.0], [-3.0, -3.0]])
    s = score(actual, predicted)
    assert s["rmse_deg.mean"] == pytest.approx(3.0) == s["rmse_deg.el_x"] == s["rmse_deg.el_y"]
