"""The cohort's reach-shape variability (issue 27 item 5): skewed, sharper or flatter speed
profiles, a corrective sub-movement, on by default, and the overlay
config/cohort_minimum_jerk.yaml that turns them off (the cohort before issue 27 item 5)."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from cohort_helpers import minimum_jerk_config, minimum_jerk_overlay

from synergy_elbow.cohort import CohortConfig, generate_recording
from synergy_elbow.cohort.trajectory import (
    PEAKEDNESS_LIMITS,
    SKEW_LIMIT,
    _stroke,
    minimum_jerk,
    peak_speed_factor,
    stroke_progress,
)
from synergy_elbow.plumbing.config import validate_config
from synergy_elbow.sanity import movement_metrics

ROOT = Path(__file__).resolve().parents[1]
TAU = np.linspace(0.0, 1.0, 4001)
SHAPES = [
    (a, b) for a in (-SKEW_LIMIT, -0.3, 0.0, 0.4, SKEW_LIMIT) for b in (*PEAKEDNESS_LIMITS, 0.5)
]


def _speed(s: np.ndarray) -> np.ndarray:
    return np.gradient(s, TAU)


def test_no_shape_is_exactlyminimum_jerk_config():
    assert np.array_equal(stroke_progress(TAU), minimum_jerk(TAU))
    assert peak_speed_factor(0.0, 0.0) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize(("skew", "peakedness"), SHAPES)
def test_a_shaped_stroke_keeps_its_ends_at_rest_and_moves_one_way(skew, peakedness):
    s = stroke_progress(TAU, skew, peakedness)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0, abs=1e-12)
    v = _speed(s)
    assert abs(v[0]) < 1e-3 and abs(v[-1]) < 1e-3  # zero velocity at both ends
    assert np.all(np.diff(s) >= -1e-12)  # monotone: the hand never turns back
    # single-peaked within the limits: the speed rises, then falls
    peak = int(np.argmax(v))
    assert np.all(np.diff(v[: peak + 1]) >= -1e-9) and np.all(np.diff(v[peak:]) <= 1e-9)


def test_skew_moves_the_peak_and_peakedness_sharpens_it():
    peak_time = [TAU[np.argmax(_speed(stroke_progress(TAU, a, 0.0)))] for a in (-0.4, 0.0, 0.4)]
    assert peak_time[0] > 0.5 == pytest.approx(peak_time[1], abs=1e-3) and peak_time[2] < 0.5
    factors = [peak_speed_factor(0.0, b) for b in (-1.0, 0.0, 0.5, 1.0)]
    assert np.all(np.diff(factors) > 0)
    assert factors[-1] == pytest.approx(2.1875 / 1.875, rel=1e-3)  # minimum snap's peak


def test_the_peak_spread_grows_with_the_peakedness_spread():
    draws = np.random.default_rng(0).standard_normal(400)
    spreads = [
        np.std([peak_speed_factor(0.0, float(sd * z)) for z in draws]) for sd in (0.1, 0.3, 0.6)
    ]
    assert spreads[0] < spreads[1] < spreads[2]


def test_a_corrected_stroke_lands_on_the_target_at_rest():
    t = np.linspace(0.0, 1.0, 2001)
    a, b, miss = np.zeros(3), np.array([0.3, 0.0, 0.0]), np.array([-0.02, 0.0, 0.01])
    pos, s = _stroke(t, 0.0, 1.0, a, b, np.zeros(3), (0.3, 0.2), miss, 0.35)
    assert np.allclose(pos[0], a) and np.allclose(pos[-1], b, atol=1e-12)
    speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)
    assert speed[0] < 1e-3 and speed[-1] < 1e-3
    # before the correction starts the hand heads for b + miss
    early = pos[t < 0.6]
    direction = (b + miss) / np.linalg.norm(b + miss)
    off = early - np.outer(early @ direction, direction)
    assert np.abs(off).max() < 1e-9


def test_parameters_of_mechanisms_that_are_off_change_nothing():
    base = generate_recording("P1", "S02", "d2", cfg=minimum_jerk_config(), seed=3)
    inert = minimum_jerk_config(speed_shape_keeps_peak=0.2, correction_duration_fraction=0.5)
    other = generate_recording("P1", "S02", "d2", cfg=inert, seed=3)
    assert base.samples.equals(other.samples) and base.meta == other.meta


def test_shaping_the_profiles_leaves_the_other_draws_alone():
    shaped = minimum_jerk_config(speed_skew_trial_sd=0.2, speed_peakedness_trial_sd=0.4)
    base = generate_recording("P1", "S02", "d2", cfg=minimum_jerk_config(), seed=3)
    other = generate_recording("P1", "S02", "d2", cfg=shaped, seed=3)
    # P1's cues are automatic: the same cue times and targets, the same traits
    assert base.events.equals(other.events) and base.meta == other.meta
    assert not base.samples.equals(other.samples)


def _merged(base: dict, overlay: dict) -> dict:
    out = dict(base)
    for k, v in overlay.items():
        out[k] = _merged(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def test_the_minimum_jerk_overlay_validates_and_only_changes_the_cohort():
    base = yaml.safe_load((ROOT / "config.yaml").read_text())
    overlay = minimum_jerk_overlay()
    assert set(overlay) == {"data"} and set(overlay["data"]) == {"synthetic"}
    cfg = validate_config(_merged(base, overlay))
    defaults = CohortConfig().model_dump(mode="json")
    for key, value in overlay["data"]["synthetic"].items():
        assert cfg["data"]["synthetic"][key] == value != defaults[key], key


def test_the_default_varies_the_reach_shape_more_thanminimum_jerk_config():
    cv = {}
    for name, cfg in [("minimum_jerk", minimum_jerk_config()), ("default", CohortConfig())]:
        rec = generate_recording("P1", "S04", "d1", cfg=cfg, seed=1)
        m = movement_metrics(rec.samples, rec.truth, rec.meta)
        g = m.groupby("target")
        cv[name] = {
            k: float((g[k].std() / g[k].mean()).median()) for k in ("peak_mean_ratio", "path_ratio")
        }
    assert cv["default"]["peak_mean_ratio"] > 2 * cv["minimum_jerk"]["peak_mean_ratio"]
    assert cv["default"]["path_ratio"] > 2 * cv["minimum_jerk"]["path_ratio"]
