"""Study 2 package: training sets, the CNN-LSTM on a planted mapping, reaching error,
similarity, the tracking check and the statistics tables (small hand-made data)."""

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from synergy_elbow.config import (
    CnnLstmConfig,
    ScenarioBConfig,
    Study2Config,
    TrainingConfig,
    validate_config,
)
from synergy_elbow.drl.rollout import TrackingError, check_tracking
from synergy_elbow.kinematics import ArmSegments, fingertip
from synergy_elbow.studies.study2 import stats as st
from synergy_elbow.studies.study2.data import across_subject_mean, pick_repetition, training_data
from synergy_elbow.studies.study2.evaluate import reach_errors, score_predictions, similarity
from synergy_elbow.studies.study2.names import evaluated_on, model_names, parse_model
from synergy_elbow.studies.study2.slices import (
    RolloutDrlSlice,
    StatisticsStudy2Slice,
    TrainSacSlice,
    TrainStudy2Slice,
)
from synergy_elbow.studies.study2.train import fit_elbow_model, predict_elbow

COLUMNS = ["sh_x", "sh_y", "sh_z", "el_x", "el_y"]
ARM = ArmSegments(0.32, 0.25, 0.19, (0.0, 0.0, 0.2))


def _curve(target: int, n: int, *, gain: float = 1.0) -> dict[str, np.ndarray]:
    """A smooth reach: shoulder paths and an elbow that is a fixed function of them."""
    phase = np.linspace(0, 1, n)
    bell = np.sin(np.pi * phase) ** 2
    sh_x = 10 * np.cos(target) * bell
    sh_y = (20 + 3 * target) * bell * gain
    sh_z = 5 + 8 * np.sin(target) * bell
    return {
        "sh_x": sh_x,
        "sh_y": sh_y,
        "sh_z": sh_z,
        "el_x": 0.8 * sh_y - 0.5 * sh_x + 40,
        "el_y": 60 + 0.6 * sh_y + 0.4 * sh_z,
    }


def _movements(subject: str, repetitions: int = 2, n: int = 80) -> pd.DataFrame:
    rows, movement = [], 0
    for rep in range(1, repetitions + 1):
        for target in range(1, 9):
            movement += 1
            rows.append(
                pd.DataFrame(
                    {
                        "protocol": "P2",
                        "subject": subject,
                        "session": "s1",
                        "movement": movement,
                        "target": target,
                        "repetition": rep,
                        "sample": np.arange(n),
                        "time_s": np.arange(n) / 120,
                        **_curve(target, n, gain=1 + 0.05 * rep),
                    }
                )
            )
    return pd.concat(rows, ignore_index=True)


def _averages(subject: str, gain: float = 1.0, n: int = 50) -> pd.DataFrame:
    rows = [
        pd.DataFrame(
            {"subject": subject, "session": "s1", "target": t, "sample": np.arange(n)}
            | _curve(t, n, gain=gain)
        )
        for t in range(1, 9)
    ]
    return pd.concat(rows, ignore_index=True)


def test_model_grid_and_evaluated_on():
    names = model_names(["S01", "S02", "S03"])
    assert names[0] == "DRL" and len(names) == 1 + 3 * 3
    assert parse_model("Hybrid_S02") == ("Hybrid", "S02")
    assert evaluated_on("HumanAvg_S02", ["S01", "S02", "S03"]) == ["S02"]
    assert evaluated_on("Sparse_S02", ["S01", "S02", "S03"]) == ["S01", "S03"]
    assert evaluated_on("DRL", ["S01", "S02"]) == ["S01", "S02"]
    with pytest.raises(ValueError, match="unknown model name"):
        parse_model("Dense_S01")


def test_pick_repetition_takes_the_nth_movement_per_target():
    movements = _movements("S01", repetitions=3)
    picked = pick_repetition(movements, targets=[1, 3], repetition=2)
    chosen = picked.groupby("movement")[["target", "repetition"]].first()
    assert sorted(chosen["target"]) == [1, 3] and set(chosen["repetition"]) == {2}
    with pytest.raises(ValueError, match="repetition 4 asked"):
        pick_repetition(movements, targets=[1], repetition=4)


def test_across_subject_mean_is_the_sample_wise_mean():
    both = pd.concat([_averages("S01", 1.0), _averages("S02", 1.2)], ignore_index=True)
    mean = across_subject_mean(both, columns=COLUMNS)
    expected = (_averages("S01", 1.0)["sh_y"] + _averages("S02", 1.2)["sh_y"]) / 2
    np.testing.assert_allclose(mean["sh_y"].to_numpy(), expected.to_numpy())


def test_training_sets_have_the_protocol_sizes():
    b = ScenarioBConfig(human_targets=[1, 3, 5, 7], drl_targets=[2, 4, 6, 8], repetition=1)
    own, drl = _movements("S01"), _movements("DRL")
    sparse = training_data("Sparse", columns=COLUMNS, movements=own, scenario_b=b)
    hybrid = training_data(
        "Hybrid", columns=COLUMNS, movements=own, drl_movements=drl, scenario_b=b
    )
    assert len(sparse) == 4 and len(hybrid) == 8
    others = pd.concat([_averages("S02"), _averages("S03", 1.1)], ignore_index=True)
    assert len(training_data("HumanAvg", columns=COLUMNS, averages=others)) == 8
    pooled = training_data("HumanAvg", columns=COLUMNS, averages=others, human_avg="subjects")
    assert len(pooled) == 16
    assert list(sparse[0].columns) == COLUMNS


def test_cnn_lstm_learns_a_planted_mapping_and_predicts_degrees():
    train = _movements("S01", repetitions=2)
    sequences = [g[COLUMNS] for _, g in train.groupby("movement")]
    fitted = fit_elbow_model(
        sequences,
        input_columns=["sh_x", "sh_y", "sh_z"],
        window=5,
        network=CnnLstmConfig(conv_channels=8, kernel_size=3, lstm_hidden=24, lstm_layers=2),
        training=TrainingConfig(epochs=60, min_epochs=60, batch_size=64, learning_rate=3e-3),
        seed=1,
    )
    test = _movements("S02", repetitions=1)
    predicted = predict_elbow(fitted.model, fitted.extra, test)
    error = predicted["predicted_el_y"] - predicted["el_y"]
    rmse = float(np.sqrt(np.mean(error**2)))
    spread = float(predicted["el_y"].std())
    assert rmse < 0.25 * spread, (rmse, spread)
    assert fitted.extra["n_windows"] == len(train)
    scores = score_predictions(predicted, model="m").set_index(["metric", "dof"])["value"]
    assert scores["rmse_deg", "el_y"] == pytest.approx(rmse)


def test_reach_error_is_zero_for_a_perfect_prediction_and_the_fk_distance_otherwise():
    moves = _movements("S01", repetitions=1)
    perfect = moves.assign(predicted_el_x=moves["el_x"], predicted_el_y=moves["el_y"])
    assert np.allclose(reach_errors(perfect, ARM)["reach_error_m"], 0.0)
    off = moves.assign(predicted_el_x=moves["el_x"], predicted_el_y=moves["el_y"] + 10.0)
    errors = reach_errors(off, ARM)
    one = off[off["movement"] == 1]
    tip = fingertip({c: one[c].to_numpy() for c in COLUMNS}, ARM)
    end = int(np.argmax(np.linalg.norm(tip - tip[0], axis=1)))
    shifted = {c: one[c].to_numpy()[end] for c in COLUMNS} | {"el_y": one["el_y"].iloc[end] + 10}
    expected = np.linalg.norm(fingertip(shifted, ARM) - tip[end])
    assert errors["reach_error_m"].iloc[0] == pytest.approx(expected)
    assert (errors["reach_error_m"] > 0.01).all()


def test_similarity_is_leave_one_out_and_sees_an_inverted_curve():
    humans = [_averages(s, g) for s, g in (("S01", 1.0), ("S02", 1.1), ("S03", 0.9))]
    drl = _averages("DRL")
    drl["sh_y"] = -drl["sh_y"]
    table = similarity(
        pd.concat([*humans, drl], ignore_index=True),
        reference=["S01", "S02", "S03"],
        columns=COLUMNS,
    )
    sh_y = table[table["dof"] == "sh_y"].groupby("subject")["r"].mean()
    assert sh_y["DRL"] == pytest.approx(-1.0)
    assert sh_y[["S01", "S02", "S03"]].min() == pytest.approx(1.0)
    assert len(table) == 4 * 8 * len(COLUMNS)


def _tracking(errors_cm):
    return pd.DataFrame(
        {
            "target": range(1, len(errors_cm) + 1),
            "movements": 4,
            "mean_error_m": np.asarray(errors_cm) / 100,
            "max_error_m": np.asarray(errors_cm) / 50,
            "hold_error_m": np.asarray(errors_cm) / 100,
        }
    )


def test_tracking_check_names_the_targets_that_miss():
    check_tracking(_tracking([1.0, 2.5, 2.9]), max_mean_error_m=0.03)
    with pytest.raises(TrackingError, match=r"2 of 3 targets.*target 2: mean 4.0 cm"):
        check_tracking(_tracking([1.0, 4.0, 5.0]), max_mean_error_m=0.03, source="p.zip")


def _metrics(kind: str, model_subject: str, test_subject: str, rmse: float) -> dict:
    return {
        "model": f"{kind}_{model_subject}",
        "kind": kind,
        "scenario": "A" if kind in ("DRL", "HumanAvg") else "B",
        "model_subject": model_subject,
        "test_subject": test_subject,
        "dof": "mean",
        "metric": "rmse_deg",
        "value": rmse,
    }


def test_table_3_1_and_a_planted_augmentation_effect():
    rng = np.random.default_rng(0)
    subjects = [f"S0{i}" for i in range(1, 7)]
    rows = []
    for m in subjects:
        for t in subjects:
            if t != m:
                rows.append(_metrics("Sparse", m, t, 8 + rng.normal(0, 0.3)))
                rows.append(_metrics("Hybrid", m, t, 6 + rng.normal(0, 0.3)))
    metrics = pd.DataFrame(rows)
    t31 = st.table_3_1(metrics)
    assert len(t31) == 6
    assert t31["improvement_pct"].between(15, 35).all()
    result = st.comparisons(metrics, alpha=0.05)["scenario_b"]
    assert result["anova"].loc["between", "p"] < 1e-6
    assert result["tukey"]["reject"].all()
    assert isinstance(st.comparisons(metrics, alpha=0.05)["scenario_a"], str)


def test_tables_keep_the_anova_rows_labels():
    """The stacked ANOVA table names each row's comparison and block; the other tables are
    labelled with their own name, and the Markdown page shows a label only where it says
    more than the table's name."""
    rng = np.random.default_rng(1)
    subjects = [f"S0{i}" for i in range(1, 5)]
    rows = [
        _metrics(kind, m, t, base + rng.normal(0, 0.3))
        for m in subjects
        for t in subjects
        if t != m
        for kind, base in (("Sparse", 8), ("Hybrid", 6), ("DRL", 9), ("HumanAvg", 7))
    ]
    metrics = pd.DataFrame(rows)
    reach = pd.DataFrame(
        {"scenario": "A", "kind": "DRL", "target": [1, 2], "reach_error_m": [0.01, 0.02]}
    )
    similarity = pd.DataFrame({"subject": ["S01"], "target": [1], "dof": ["el_x"], "r": [0.9]})
    results = st.comparisons(metrics, alpha=0.05)
    tables = st.study2_tables(metrics, reach, similarity, results)
    anova = tables["anova"]["table"]
    assert anova.str.startswith("scenario_b.").any() and (anova != "anova").all()
    for name in ("scenario_a", "table_3_1", "similarity"):
        assert (tables[name]["table"] == name).all()
    page = st.tables_markdown(tables)
    assert "scenario_b.anova" in page and "## similarity" not in page


CONFIG = validate_config({})
CONTEXT = {"synthetic": True, "subjects": ["S01", "S02"], "trace_subject": "S02"}


def test_slices_hold_the_config_values():
    """Each rule's slice holds the validated config's own values (typed as there): the
    study-2 trainer with the default arithmetic (auto precision, fused Adam), ints as ints."""
    s2 = Study2Config.model_validate(CONFIG["study2"])
    sac = TrainSacSlice.model_validate(TrainSacSlice.of(CONFIG))
    assert (sac.total_steps, sac.reward, sac.sac) == (s2.drl.total_steps, s2.drl.reward, s2.drl.sac)
    rollout = RolloutDrlSlice.model_validate(RolloutDrlSlice.of(CONFIG))
    assert rollout.reward == s2.drl.reward and rollout.repetitions == s2.drl.repetitions
    assert rollout.max_mean_error_m == s2.drl.max_mean_error_m
    train = TrainStudy2Slice.model_validate(TrainStudy2Slice.of(CONFIG))
    assert (train.network, train.training, train.scenario_b) == (
        s2.network,
        s2.training,
        s2.scenario_b,
    )
    assert (train.input_columns, train.window, train.human_avg) == (
        s2.input_columns,
        s2.window,
        s2.human_avg,
    )
    assert train.training.precision == "auto" and train.training.fused_adam
    assert train.train_session == CONFIG["preprocess"]["train_session"]["P2"]
    assert type(TrainStudy2Slice.of(CONFIG)["window"]) is int
    stats = StatisticsStudy2Slice.model_validate(StatisticsStudy2Slice.of(CONFIG, **CONTEXT))
    assert (stats.alpha, stats.max_mean_error_m) == (s2.alpha, s2.drl.max_mean_error_m)
    assert (stats.synthetic, stats.subjects, stats.trace_subject) == tuple(CONTEXT.values())
    assert stats.columns == COLUMNS and stats.train_session == train.train_session


@pytest.mark.parametrize(
    "cls,context",
    [
        (TrainSacSlice, {}),
        (RolloutDrlSlice, {}),
        (TrainStudy2Slice, {}),
        (StatisticsStudy2Slice, CONTEXT),
    ],
)
def test_slices_reject_keys_outside_them(cls, context):
    with pytest.raises(ValidationError, match="extra"):
        cls.model_validate(cls.of(CONFIG, **context) | {"seed": 1})
