"""Segmentation recovers the generator's known movement boundaries: exactly on minimum-jerk
reaches (the cohort before its calibration), within the threshold's cut on the default
cohort's shaped ones."""

import numpy as np
import pytest
from cohort_helpers import minimum_jerk_config

from synergy_elbow.cohort import CohortConfig, generate_recording
from synergy_elbow.plumbing.config import validate_config
from synergy_elbow.preprocess import butterworth_lowpass, check_recording, segment_recording

CFG = validate_config({})["preprocess"]
# The 5 %-of-peak criterion lags a minimum-jerk onset by 6 % of the reach duration (speed
# 30 t^2 (1-t)^2 / 1.875 reaches 5 % of its peak at t = 0.059): 40-100 ms for these reaches.
# 0.15 s bounds that lag and the sensor noise on top of it.
TOLERANCE_S = 0.15


def _segments(protocol, subject, session, *, cues: bool, cohort=None):
    cohort = cohort or minimum_jerk_config()
    rec = generate_recording(protocol, subject, session, cfg=cohort, seed=11)
    clean = check_recording(rec.samples, source="gen", fs_hz=120, max_gap_s=0.25, min_duration_s=3)
    filtered = butterworth_lowpass(clean, fs_hz=120, **CFG["filter"])
    movements = segment_recording(
        filtered, rec.events if cues else None, source="gen", fs_hz=120, **CFG["segment"]
    )
    found = movements.groupby("movement").agg(
        onset=("onset_s", "first"), end=("time_s", "max"), target=("target", "first")
    )
    found["offset"] = found["onset"] + found["end"]
    return found, rec.truth


@pytest.mark.parametrize(
    ("protocol", "subject", "session"),
    [("P1", "S02", "d2"), ("P2", "S03", "s2"), ("P3", "S04", "s1"), ("P3", "A01", "s1")],
)
def test_cued_segmentation_finds_every_movement_at_its_boundaries(protocol, subject, session):
    found, truth = _segments(protocol, subject, session, cues=True)
    assert len(found) == len(truth)
    assert found["target"].tolist() == truth["target"].tolist()
    np.testing.assert_allclose(found["onset"], truth["onset_s"], atol=TOLERANCE_S)
    np.testing.assert_allclose(found["offset"], truth["offset_s"], atol=TOLERANCE_S)
    assert (found["onset"] >= truth["onset_s"] - 0.02).all()  # a threshold can only lag


def test_onset_detection_without_cues_recovers_the_same_movements():
    found, truth = _segments("P2", "S01", "s1", cues=False)
    assert len(found) == len(truth)
    assert found["target"].isna().all()
    np.testing.assert_allclose(found["onset"], truth["onset_s"], atol=TOLERANCE_S)
    np.testing.assert_allclose(found["offset"], truth["offset_s"], atol=TOLERANCE_S)


@pytest.mark.parametrize(
    ("protocol", "subject", "session"), [("P1", "S02", "d2"), ("P3", "A01", "s1")]
)
def test_shaped_reaches_are_found_within_the_thresholds_cut(protocol, subject, session):
    """The default cohort's strokes start slowly or end in a long slow tail (skew,
    peakedness, the correction): a 5 %-of-peak threshold then starts a movement later and
    ends it earlier than the planned stroke, by up to a third of a reach, never the other
    way. Every movement is still found, in order, on its target, inside its own stroke."""
    found, truth = _segments(protocol, subject, session, cues=True, cohort=CohortConfig())
    assert len(found) == len(truth)
    assert found["target"].tolist() == truth["target"].tolist()
    assert (found["onset"] >= truth["onset_s"] - 0.02).all()
    assert (found["onset"] < truth["reach_end_s"]).all()
    assert (found["offset"] <= truth["offset_s"] + 0.02).all()
    assert (found["offset"] > truth["return_start_s"]).all()
