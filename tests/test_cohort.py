"""Properties of the embedded synthetic cohort (no golden numbers)."""

import json

import numpy as np
import pandas as pd
import pytest
from cohort_helpers import minimum_jerk_config
from pydantic import ValidationError

from synergy_elbow.angles import ARM_ANGLES, HEAD
from synergy_elbow.cohort import SESSIONS, CohortConfig, generate_recording, subject_ids
from synergy_elbow.kinematics import ArmSegments, fingertip
from synergy_elbow.plumbing.config import validate_config
from synergy_elbow.slices import COHORT_COUNTS, GenerateRecordingSlice
from synergy_elbow.targets import segments_of

CFG = CohortConfig()
CLEAN = CohortConfig(sensor_noise_deg=(0.0, 0.0), drift_deg_per_sqrt_min=0.0)


def _segments(meta: dict) -> ArmSegments:
    s = meta["segments"]
    return ArmSegments(s["upper_arm_m"], s["forearm_m"], s["hand_m"], tuple(s["shoulder"]))


def _tip(samples: pd.DataFrame, meta: dict, idx: np.ndarray) -> np.ndarray:
    return fingertip({c: samples[c].to_numpy()[idx] for c in ARM_ANGLES}, _segments(meta))


def _at(rec, times: pd.Series) -> np.ndarray:
    return np.searchsorted(rec.samples["time_s"].to_numpy(), times.to_numpy())


@pytest.fixture(scope="module")
def clean() -> dict:
    return {
        (p, s): generate_recording(p, "S01", s, cfg=CLEAN, seed=7)
        for p in SESSIONS
        for s in SESSIONS[p]
    }


def test_config_forbids_unknown_fields_and_ids() -> None:
    with pytest.raises(ValidationError):
        CohortConfig(not_a_field=1)
    assert subject_ids(CFG, "P1") == [f"S{i:02d}" for i in range(1, 15)]
    assert subject_ids(CFG, "P3")[-1] == "A01" and len(subject_ids(CFG, "P3")) == 7
    assert all(f.description for f in CohortConfig.model_fields.values())


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="sessions"):
        generate_recording("P3", "S01", "s2", cfg=CFG, seed=0)
    with pytest.raises(ValueError, match="S<nn>"):
        generate_recording("P2", "X07", "s1", cfg=CFG, seed=0)


def test_a_subject_beyond_the_default_counts_is_generated() -> None:
    """The workflow's recording slice leaves the subject counts out (at their defaults: P2
    has 6), so a config with a 7th P2 subject must still generate S07 (and as an able-bodied
    subject: its elbow is recorded)."""
    rec = generate_recording("P2", "S07", "s1", cfg=CFG, seed=0)
    assert {"el_x", "el_y"} <= set(rec.samples.columns)
    assert not rec.meta["amputee"]


def test_deterministic_given_seed() -> None:
    a = generate_recording("P2", "S02", "s1", cfg=CFG, seed=3)
    b = generate_recording("P2", "S02", "s1", cfg=CFG, seed=3)
    c = generate_recording("P2", "S02", "s1", cfg=CFG, seed=4)
    pd.testing.assert_frame_equal(a.samples, b.samples)
    pd.testing.assert_frame_equal(a.events, b.events)
    assert a.meta == b.meta
    assert not np.allclose(a.samples["sh_y"].iloc[:1000], c.samples["sh_y"].iloc[:1000])


def test_traits_shared_between_sessions_and_independent_of_cohort_size() -> None:
    s1 = generate_recording("P2", "S03", "s1", cfg=CFG, seed=5)
    s2 = generate_recording("P2", "S03", "s2", cfg=CFG, seed=5)
    small = generate_recording(
        "P2",
        "S03",
        "s1",
        cfg=CFG.model_copy(update={"subjects": {"P1": 14, "P2": 3, "P3": 6}}),
        seed=5,
    )
    assert s1.meta["segments"] == s2.meta["segments"] and s1.meta["style"] == s2.meta["style"]
    assert not s1.events["target"].equals(s2.events["target"])
    pd.testing.assert_frame_equal(s1.samples, small.samples)
    other = generate_recording("P2", "S04", "s1", cfg=CFG, seed=5)
    assert other.meta["segments"] != s1.meta["segments"]


@pytest.mark.parametrize("protocol", sorted(SESSIONS))
def test_columns_and_sampling(protocol: str, clean: dict) -> None:
    rec = clean[(protocol, SESSIONS[protocol][0])]
    expected = ["time_s", *ARM_ANGLES] + (list(HEAD) if protocol == "P3" else [])
    assert list(rec.samples.columns) == expected
    assert (rec.samples.dtypes == np.float64).all()
    assert np.allclose(np.diff(rec.samples["time_s"]), 1 / 120) and rec.meta["fs_hz"] == 120
    assert rec.samples["time_s"].iloc[0] == 0.0
    json.dumps(rec.meta)
    assert set(rec.meta["targets"]) == {str(k) for k in range(1, 9)}


def test_amputee_has_no_elbow_columns() -> None:
    rec = generate_recording("P3", "A01", "s1", cfg=CFG, seed=1)
    assert list(rec.samples.columns) == ["time_s", "sh_x", "sh_y", "sh_z", *HEAD]
    assert rec.meta["amputee"] is True


def test_movement_counts(clean: dict) -> None:
    counts = {key: len(rec.events) for key, rec in clean.items()}
    assert counts == {
        ("P1", "d1"): 120,
        ("P1", "d2"): 35,
        ("P2", "s1"): 32,
        ("P2", "s2"): 32,
        ("P3", "s1"): 40,
    }
    d1 = clean[("P1", "d1")].events
    assert (d1.groupby("target")["repetition"].max() == 15).all()
    assert d1["target"].between(1, 8).all()
    few = generate_recording(
        "P3", "S02", "s1", cfg=CFG.model_copy(update={"p3_repetitions": 2}), seed=1
    )
    assert len(few.events) == 16 and len(few.truth) == 16


def test_timing_structure(clean: dict) -> None:
    for (protocol, _), rec in clean.items():
        ev, tr = rec.events, rec.truth
        assert (np.diff(ev["cue_on_s"]) > 0).all()
        assert (tr["onset_s"] > ev["cue_on_s"] + 0.1).all()
        assert (tr["reach_end_s"] < tr["return_start_s"]).all()
        assert (tr["offset_s"].iloc[:-1].to_numpy() < tr["onset_s"].iloc[1:].to_numpy()).all()
        assert tr["onset_s"].iloc[0] >= 1.0
        assert rec.samples["time_s"].iloc[-1] - tr["offset_s"].iloc[-1] >= 0.9
        if protocol == "P2":
            assert (tr["offset_s"] <= ev["cue_off_s"] + 1e-9).all()
        assert ev["cue_off_s"].isna().all() == (protocol == "P3")


@pytest.mark.parametrize("key", [("P1", "d1"), ("P2", "s1"), ("P3", "s1")])
def test_fingertip_reaches_targets(key: tuple[str, str], clean: dict) -> None:
    rec = clean[key]
    tip = _tip(rec.samples, rec.meta, _at(rec, rec.truth["reach_end_s"]))
    target = np.array([rec.meta["targets"][str(t)] for t in rec.truth["target"]])
    err = np.linalg.norm(tip - target, axis=1)
    assert np.percentile(err, 95) < 0.02 and err.max() < 0.035
    rest = _tip(rec.samples, rec.meta, _at(rec, rec.truth["onset_s"]))
    assert np.linalg.norm(rest - rec.meta["rest"], axis=1).max() < 0.03


def test_bell_shaped_minimum_jerk_reaches() -> None:
    cfg = minimum_jerk_config(sensor_noise_deg=(0.0, 0.0), drift_deg_per_sqrt_min=0.0)
    rec = generate_recording("P3", "S01", "s1", cfg=cfg, seed=7)
    t = rec.samples["time_s"].to_numpy()
    for row in rec.truth.itertuples():
        idx = np.arange(np.searchsorted(t, row.onset_s), np.searchsorted(t, row.reach_end_s))
        pos = _tip(rec.samples, rec.meta, idx)
        speed = np.linalg.norm(np.gradient(pos, 1 / 120, axis=0), axis=1)
        length = np.linalg.norm(np.diff(pos, axis=0), axis=1).sum()
        ratio = speed.max() * (len(idx) / 120) / length
        assert 1.75 < ratio < 2.0
        assert 0.35 < np.argmax(speed) / len(idx) < 0.65
        assert speed[0] < 0.05 * speed.max() and speed[-1] < 0.05 * speed.max()


def test_durations_in_human_range(clean: dict) -> None:
    for rec in clean.values():
        out = rec.truth["reach_end_s"] - rec.truth["onset_s"]
        # onset to reach end, the whole stroke: the real people's reaches take up to
        # 1.17-1.29 s (p95) within the 10 %-of-peak window alone, which leaves out the slow
        # ends (docs/cohort.md, "Against real people")
        assert out.between(0.3, 2.0).all()
        assert out.std() > 0.01


def test_subjects_differ_in_posture() -> None:
    means = []
    for subject in ("S01", "S02", "S03"):
        rec = generate_recording("P2", subject, "s1", cfg=CLEAN, seed=2)
        idx = _at(rec, rec.truth["reach_end_s"])
        at = rec.samples.iloc[idx].assign(target=rec.truth["target"].to_numpy())
        means.append(at.groupby("target")[list(ARM_ANGLES)].mean())
    for a, b in ((0, 1), (0, 2), (1, 2)):
        assert (means[a] - means[b]).abs().to_numpy().max() > 3.0


def test_the_posture_puts_the_fingertip_where_asked_and_the_offset_turns_the_swivel() -> None:
    """``arm_posture`` (a recording's angles, the closed loop's intact elbow) is an exact
    inverse of the forward kinematics, and a swivel offset turns the elbow about the
    shoulder-fingertip axis by that much, the fingertip where it was."""
    from synergy_elbow.cohort.geometry import layout_p3
    from synergy_elbow.cohort.ik import swivel_of
    from synergy_elbow.cohort.recording import arm_posture
    from synergy_elbow.cohort.traits import draw_traits
    from synergy_elbow.kinematics import arm_points

    traits = draw_traits(CLEAN, 0, "P3", "S01")
    rest, targets = layout_p3(CLEAN, traits)
    tips = np.array(list(targets.values()))
    plain = arm_points(arm_posture(CLEAN, "P3", traits, rest, tips), traits.segments)
    turned = arm_points(
        arm_posture(CLEAN, "P3", traits, rest, tips, swivel_offset_deg=15.0), traits.segments
    )
    for points in (plain, turned):
        np.testing.assert_allclose(points["fingertip"], tips, atol=1e-9)
    turn = swivel_of(tips, turned["elbow"], traits.segments) - swivel_of(
        tips, plain["elbow"], traits.segments
    )
    np.testing.assert_allclose(turn, 15.0, atol=1e-6)


def test_head_turns_towards_target_side(clean: dict) -> None:
    rec = clean[("P3", "s1")]
    yaw = rec.samples["hd_y"].to_numpy()[_at(rec, rec.truth["reach_end_s"])]
    right = rec.truth["target"].to_numpy() % 2 == 0  # even targets are on the right
    assert yaw[right].max() < yaw[~right].min()  # yaw is + to the left
    assert np.abs(rec.samples["hd_z"]).max() < 15.0


def test_head_leads_the_hand(clean: dict) -> None:
    rec = clean[("P3", "s1")]
    t = rec.samples["time_s"].to_numpy()
    yaw = rec.samples["hd_y"].to_numpy()
    row = rec.truth.iloc[1]
    i0 = np.searchsorted(t, row.onset_s)
    assert abs(yaw[i0] - yaw[i0 - 60]) > 0.1  # already turning when the hand leaves rest


def test_sensor_noise_and_drift_are_bounded() -> None:
    noisy = generate_recording("P1", "S05", "d2", cfg=CFG, seed=9)
    clean = generate_recording("P1", "S05", "d2", cfg=CLEAN, seed=9)
    err = noisy.samples[list(ARM_ANGLES)] - clean.samples[list(ARM_ANGLES)]
    white = np.diff(err.to_numpy(), axis=0).std() / np.sqrt(2)
    low, high = CFG.sensor_noise_deg
    assert 0.8 * low < white < 1.2 * high
    assert 0.1 < err.abs().to_numpy().max() < 25.0


def _avatar_misses_cm(cfg: CohortConfig, subject: str) -> np.ndarray:
    """Per movement, how far the fingertip of the recorded angles passes from its target
    (cm): what the avatar that the suit drives would do in the virtual workspace."""
    rec = generate_recording("P3", subject, "s1", cfg=cfg, seed=11)
    arm = segments_of(rec.meta)  # with the shoulder's place in the thorax
    tip = fingertip({c: rec.samples[c].to_numpy() for c in ARM_ANGLES}, arm)
    time_s = rec.samples["time_s"].to_numpy()
    misses = []
    starts = rec.events["cue_on_s"].to_numpy()
    ends = np.append(starts[1:], time_s[-1])  # P3 cues end on contact: up to the next one
    for cue, end in zip(rec.events.itertuples(), ends, strict=True):
        window = (time_s >= cue.cue_on_s) & (time_s < end)
        target = np.asarray(rec.meta["targets"][str(cue.target)])
        misses.append(100 * np.linalg.norm(tip[window] - target, axis=1).min())
    return np.asarray(misses)


def test_p3_avatar_reaches_the_virtual_targets_despite_the_drift():
    """P3 is a virtual workspace: the subject touches each target with the avatar the suit
    drives, so the recorded angles reach it at contact; with the drift left uncompensated
    (a real target, a real arm) the same recording misses by the drift."""
    with_feedback = _avatar_misses_cm(CFG, "S02")
    blind = _avatar_misses_cm(CFG.model_copy(update={"avatar_feedback": {"P3": False}}), "S02")
    assert with_feedback.max() < 2.5
    assert blind.max() > with_feedback.max() + 1.0


def test_recording_slice_holds_the_cohort_but_not_its_counts():
    """A recording's slice: the config's cohort parameters (a new subject re-runs no other
    recording), generating exactly what the whole cohort config generates."""
    synthetic = {"subjects": {"P1": 2, "P2": 3, "P3": 2}, "p2_repetitions": 2, "fs_hz": 100.0}
    config = validate_config({"data": {"synthetic": synthetic}})
    built = GenerateRecordingSlice.of(config)
    assert not set(COHORT_COUNTS) & set(built)
    cohort = GenerateRecordingSlice.model_validate(built).cohort()
    whole = CohortConfig.model_validate(config["data"]["synthetic"])
    assert cohort.model_dump(exclude=set(COHORT_COUNTS)) == whole.model_dump(
        exclude=set(COHORT_COUNTS)
    )
    assert type(cohort.p2_repetitions) is int and cohort.fs_hz == 100.0
    a = generate_recording("P2", "S02", "s1", cfg=cohort, seed=3)
    b = generate_recording("P2", "S02", "s1", cfg=whole, seed=3)
    pd.testing.assert_frame_equal(a.samples, b.samples, check_exact=True)
    assert a.meta == b.meta
    with pytest.raises(ValidationError, match="Extra inputs"):
        GenerateRecordingSlice.model_validate({**built, "subjects": {"P2": 3}})
