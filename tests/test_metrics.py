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
    actual = np.array([[0.0, 10.0], [5.0, 20.0], [10.0, 30.0], [15.0, 40.0]])
    predicted = actual + np.array([[3.0, -3.0], [-3.0, 3.0], [3.0, 3.0], [-3.0, -3.0]])
    s = score(actual, predicted)
    assert s["rmse_deg.mean"] == pytest.approx(3.0) == s["rmse_deg.el_x"] == s["rmse_deg.el_y"]


def test_movement_rmse_sd_and_per_target_r():
    import pandas as pd

    from synergy_elbow.metrics import movement_rmse_sd, per_target_r

    actual = np.zeros((6, 2))
    predicted = np.array([[1.0, 1.0]] * 3 + [[3.0, 3.0]] * 3)  # movement RMSEs 1 and 3
    assert movement_rmse_sd(actual, predicted, [1, 1, 1, 2, 2, 2]) == pytest.approx(
        np.std([1, 3], ddof=1)
    )
    assert movement_rmse_sd(actual, predicted, [1] * 6) == 0.0
    t = np.linspace(0, 1, 50)
    table = pd.DataFrame(
        {
            "target": [1] * 50 + [2] * 50,
            "el_x": np.r_[t, t],
            "el_y": np.r_[t**2, t**2],
            "predicted_el_x": np.r_[2 * t + 1, -t],  # target 1 perfect in shape, 2 reversed
            "predicted_el_y": np.r_[t**2, t**2],
        }
    )
    r = per_target_r(table).set_index(["target", "dof"])["r"]
    assert r[(1, "el_x")] == pytest.approx(1.0) and r[(2, "el_x")] == pytest.approx(-1.0)
    assert r[(1, "el_y")] == pytest.approx(1.0)
