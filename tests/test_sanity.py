"""Properties of the cohort sanity report."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from cohort_helpers import minimum_jerk_config

from synergy_elbow import sanity
from synergy_elbow.cohort import CohortConfig, generate_recording

CLEAN = CohortConfig(sensor_noise_deg=(0.0, 0.0), drift_deg_per_sqrt_min=0.0)
# every reach one minimum-jerk stroke, whose peak/mean speed the report's reference knows
CLEAN_MINIMUM_JERK = minimum_jerk_config(sensor_noise_deg=(0.0, 0.0), drift_deg_per_sqrt_min=0.0)


@pytest.fixture(scope="module")
def rec():
    return generate_recording("P3", "S02", "s1", cfg=CLEAN_MINIMUM_JERK, seed=11)


@pytest.fixture(scope="module")
def metrics(rec):
    return sanity.movement_metrics(rec.samples, rec.truth, rec.meta)


def test_minimum_jerk_reference_values() -> None:
    assert sanity.minimum_jerk_peak_mean(0.0) == pytest.approx(1.875)
    assert sanity.minimum_jerk_peak_mean(0.1) < 1.875
    assert sanity.minimum_jerk_speed(np.array([0.0, 0.5, 1.0]), threshold=0.1) == (
        pytest.approx([0.1, 1.0, 0.1])
    )


def test_metrics_of_minimum_jerk_cohort(rec, metrics) -> None:
    assert len(metrics) == len(rec.truth)
    for col in (*sanity.METRICS, "target", "repetition", "range_el_y_deg", "subject"):
        assert col in metrics
    ref = sanity.minimum_jerk_peak_mean(0.10)
    assert metrics["peak_mean_ratio"].median() == pytest.approx(ref, rel=0.05)
    assert metrics["path_ratio"].between(1.0, 1.05).all()
    assert metrics["max_deviation_ratio"].between(0.0, 0.12).all()
    assert metrics["duration_s"].between(0.2, 1.5).all()
    out = rec.truth["reach_end_s"] - rec.truth["onset_s"]
    assert (metrics["duration_s"].to_numpy() <= out.to_numpy() + 0.02).all()


def test_metrics_need_elbow_columns() -> None:
    amp = generate_recording("P3", "A01", "s1", cfg=CLEAN, seed=11)
    with pytest.raises(ValueError, match="el_x"):
        sanity.movement_metrics(amp.samples, amp.truth, amp.meta)


def test_noisy_recording_still_bell_shaped() -> None:
    noisy = generate_recording("P2", "S01", "s1", cfg=CohortConfig(), seed=11)
    m = sanity.movement_metrics(noisy.samples, noisy.truth, noisy.meta)
    assert 1.4 < m["peak_mean_ratio"].median() < 1.9
    assert m["path_ratio"].median() < 1.1


def test_reference_and_summary(metrics) -> None:
    ref = sanity.published_reference()
    assert set(sanity.METRICS) <= set(ref["metric"])
    assert (ref["low"] <= ref["high"]).all() and ref["source"].str.len().gt(10).all()
    summary = sanity.summarise(metrics, ref)
    assert list(summary["metric"]) == list(sanity.METRICS)
    assert ((summary["p5"] <= summary["median"]) & (summary["median"] <= summary["p95"])).all()


def test_ranges_and_profiles(rec) -> None:
    ranges = sanity.recording_ranges(rec.samples)
    assert (ranges["range_deg"] > 0).all() and "hd_y" in set(ranges["angle"])
    prof = sanity.speed_profiles(rec.samples, rec.truth.iloc[:5], rec.meta)
    mean = prof.groupby("phase")["speed_norm"].mean()
    assert 0.35 < mean.idxmax() < 0.65 and mean.max() > 0.9


def test_plot_sanity_writes_png(rec, metrics, tmp_path) -> None:
    prof = sanity.speed_profiles(rec.samples, rec.truth, rec.meta)
    out = sanity.plot_sanity(
        metrics, sanity.published_reference(), tmp_path / "s.png", profiles=prof
    )
    assert out.exists() and out.stat().st_size > 10_000


def _movements(rec, step: int):
    """The recording's true movements as a pipeline ``movements`` table, every ``step``-th
    sample (a pipeline rate of fs / step)."""
    s = rec.samples.iloc[::step]
    parts = []
    for k, b in enumerate(rec.truth.itertuples()):
        part = s[(s["time_s"] >= b.onset_s) & (s["time_s"] <= b.offset_s)]
        parts.append(part.assign(movement=k, onset_s=b.onset_s, time_s=part["time_s"] - b.onset_s))
    keys = {k: rec.meta[k] for k in ("protocol", "subject", "session")}
    return pd.concat(parts, ignore_index=True).assign(**keys)


def test_cohort_metrics_use_the_pipelines_rate_not_the_recordings(rec) -> None:
    """Movements resampled to another rate than the recording's (preprocess.fs_hz against
    the metadata's fs_hz) keep their reach speeds: the speed is differentiated at the rate
    the movements have."""
    key = (rec.meta["protocol"], rec.meta["subject"], rec.meta["session"])
    at_fs, *_ = sanity.cohort_metrics([_movements(rec, 1)], {key: rec.meta}, fs_hz=120.0)
    at_half, *_ = sanity.cohort_metrics([_movements(rec, 2)], {key: rec.meta}, fs_hz=60.0)
    ratio = at_half["peak_speed_m_s"].median() / at_fs["peak_speed_m_s"].median()
    assert rec.meta["fs_hz"] == 120.0
    assert ratio == pytest.approx(1.0, abs=0.03)


def test_a_gap_between_movements_makes_no_speed(rec) -> None:
    """Movements that do not abut each get their own speed: the jump from one's last sample
    to the next's first is no reach. Here each movement is cut at its return, so it ends at
    the target and the next one starts at rest."""
    key = (rec.meta["protocol"], rec.meta["subject"], rec.meta["session"])
    outward = rec.truth.assign(offset_s=rec.truth["return_start_s"])
    table = _movements(replace(rec, truth=outward), 1)
    got, *_ = sanity.cohort_metrics([table], {key: rec.meta}, fs_hz=120.0)
    want = sanity.movement_metrics(rec.samples, outward, rec.meta, cutoff_hz=None)
    np.testing.assert_allclose(got["peak_speed_m_s"], want["peak_speed_m_s"], rtol=1e-6)
    np.testing.assert_allclose(got["duration_s"], want["duration_s"])


def _marker_reach(distance_m=0.3, duration_s=0.8, fs=100.0, bow=0.0):
    """A fingertip marker (mm) at rest, a minimum-jerk reach (bowed sideways by ``bow`` of
    the distance at mid-path), and rest again."""
    t = np.arange(0, duration_s + 1.0, 1 / fs)
    tau = np.clip((t - 0.5) / duration_s, 0, 1)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    x = 1000 * distance_m * s
    y = 1000 * bow * distance_m * np.sin(np.pi * s)
    return pd.DataFrame({"time_s": t, "RFTP_X": x, "RFTP_Y": y, "RFTP_Z": np.zeros_like(t)})


def test_real_reach_metrics_of_a_minimum_jerk_marker_reach():
    from synergy_elbow.sanity_real import real_reach_metrics

    trials = {("R1", "F", 1): _marker_reach(), ("R1", "A", 1): _marker_reach(bow=0.2)}
    trials[("R1", "D", 1)] = _marker_reach()  # drinking: not a reach, left out
    m = real_reach_metrics(trials).set_index("task")
    assert sorted(m.index) == ["A", "F"]
    assert m.loc["F", "path_ratio"] == pytest.approx(1.0, abs=1e-3)
    assert m.loc["F", "distance_m"] == pytest.approx(0.3 * 0.99, rel=0.02)  # 10 % window
    # within 5 %: the 6 Hz low-pass widens the profile's 10 % window a little
    peak_mean = sanity.minimum_jerk_peak_mean()
    assert m.loc["F", "peak_mean_ratio"] == pytest.approx(peak_mean, rel=0.05)
    assert m.loc["F", "peak_speed_m_s"] == pytest.approx(1.875 * 0.3 / 0.8, rel=0.03)
    assert m.loc["A", "max_deviation_ratio"] == pytest.approx(0.2, rel=0.1)
    assert m.loc["A", "path_ratio"] > 1.05


def test_the_fixed_learner_sees_a_planted_offset_between_people_only_across_them():
    """Elbow = f(shoulder) + a per-subject offset: within a subject the learner is near
    exact; across subjects its error is about the offsets' spread."""
    from synergy_elbow.sanity_real import learner_scores, spread

    rng = np.random.default_rng(0)
    parts = []
    for k, offset in enumerate([-10.0, 0.0, 10.0, 5.0]):
        for rep in range(1, 6):
            phase = np.linspace(0, 2 * np.pi, 200)  # the same movement, repeated with noise
            x = np.column_stack([np.sin(phase), np.cos(phase)]) + rng.normal(0, 0.02, (200, 2))
            y = 30 * np.sin(x[:, 0]) + 20 * x[:, 1] + offset
            parts.append(
                pd.DataFrame({"a": x[:, 0], "b": x[:, 1], "y": y}).assign(
                    subject=f"S{k}", group="F", rank=rep
                )
            )
    scores = learner_scores(pd.concat(parts, ignore_index=True), x=["a", "b"], y="y")
    by = scores.groupby("split")["rmse_deg"].mean()
    assert by["within"] < 2.0
    assert by["across"] > 5.0
    assert set(scores.groupby("split")["subject"].nunique()) == {4}
    metrics = pd.DataFrame(
        {"g": [1, 1, 1, 2, 2], **{m: [1.0, 2.0, 3.0, 5.0, 5.0] for m in sanity.METRICS}}
    )
    assert spread(metrics, ["g"])["duration_s"] == pytest.approx(0.5)  # group 2 has 2 only
