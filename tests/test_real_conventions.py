"""studies.real.conventions: CAST landmarks, marker-derived angles, crop alignment."""

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from synergy_elbow.io.ue_adl import load_angles, load_markers, load_static
from synergy_elbow.studies.real.conventions import (
    CLUSTERS,
    agreement,
    align_trial,
    calibrate,
    crop_offset,
    elbow_flexion_deg,
    forearm_rotation_deg,
    humerus_frame,
    offset_spread,
    reconstruct,
    rigid_fit,
    thorax_frame,
)

RNG = np.random.default_rng(7)
CLUSTER = np.array([[0.0, 0, 0], [60, 5, 0], [10, 70, 5], [5, 10, 50]])  # mm, not coplanar
LANDMARK = np.array([30.0, -40.0, 20.0])


def _frame(cluster: np.ndarray, landmark: np.ndarray) -> pd.DataFrame:
    """A trial with the RUAR cluster (T, 4, 3) and the landmark RLEP (T, 3)."""
    cols = {
        f"{m}_{a}": cluster[:, i, j]
        for i, m in enumerate(CLUSTERS["RUAR"])
        for j, a in enumerate("XYZ")
    }
    cols |= {f"RLEP_{a}": landmark[:, j] for j, a in enumerate("XYZ")}
    return pd.DataFrame(cols)


def _moved(n: int) -> tuple[np.ndarray, np.ndarray]:
    rot = Rotation.random(n, random_state=3).as_matrix()
    shift = RNG.normal(0, 500, (n, 3))
    return np.einsum("tij,nj->tni", rot, CLUSTER) + shift[:, None], rot @ LANDMARK + shift


def test_rigid_fit_recovers_a_known_pose():
    moved, _ = _moved(20)
    rot, shift = rigid_fit(CLUSTER, moved)
    np.testing.assert_allclose(np.einsum("tij,nj->tni", rot, CLUSTER) + shift[:, None], moved)
    np.testing.assert_allclose(np.linalg.det(rot), 1.0)


def test_a_landmark_calibrated_in_a_swaying_static_returns_exactly_in_any_pose():
    static = _frame(*_moved(30))  # the static trial itself moves: calibration must not blur
    cluster, landmark = _moved(50)
    cal = calibrate(static.rename(columns=lambda c: c), "RLEP", "RUAR")
    got, residual = reconstruct(cal, _frame(cluster, landmark))
    np.testing.assert_allclose(got, landmark, atol=1e-8)
    assert residual.max() < 1e-8


def test_the_rigid_fit_residual_measures_a_deformed_cluster():
    cluster, landmark = _moved(5)
    cal = calibrate(_frame(cluster, landmark), "RLEP", "RUAR")
    bent = cluster.copy()
    bent[:, 0] += [2.0, 0.0, 0.0]  # one marker slides 2 mm on the skin
    _, residual = reconstruct(cal, _frame(bent, landmark))
    assert np.all((residual > 0.5) & (residual < 2.0))


def _arm(flexion_deg: float, rotation_deg: float) -> dict[str, np.ndarray]:
    """A right arm hanging along -Y (ISB-like axes: X anterior, Z lateral), the elbow bent
    forward by ``flexion_deg`` and the forearm rotated by ``rotation_deg`` (+ pronation)."""
    el = np.array([0.0, -300.0, 0.0])
    lep, mep = el + [0, 0, 40.0], el - [0, 0, 40.0]
    flex = Rotation.from_rotvec([0, 0, np.radians(flexion_deg)])  # forearm swings to +X
    pron = Rotation.from_rotvec([0, np.radians(rotation_deg), 0])  # about +Y: proximal
    wr = el + flex.apply([0, -250.0, 0])
    spr = wr + flex.apply(pron.apply([0, 0, 30.0]))  # radial styloid lateral when supinated
    spu = wr + flex.apply(pron.apply([0, 0, -30.0]))
    one = {"gth": np.zeros(3), "lep": lep, "mep": mep, "spr": spr, "spu": spu}
    turn = Rotation.random(random_state=11)  # the whole arm anywhere in the lab
    return {k: turn.apply(v)[None, :] + [100.0, 200.0, 300.0] for k, v in one.items()}


@pytest.mark.parametrize("flexion", [0.0, 30.0, 90.0, 140.0])
def test_elbow_flexion_is_the_angle_between_the_segment_axes(flexion):
    arm = _arm(flexion, 0.0)
    assert elbow_flexion_deg(**arm)[0] == pytest.approx(flexion, abs=1e-6)


@pytest.mark.parametrize("rotation", [-60.0, 0.0, 45.0, 90.0, 150.0])
@pytest.mark.parametrize("flexion", [0.0, 90.0])
def test_forearm_rotation_is_signed_pronation_about_the_forearm(rotation, flexion):
    arm = _arm(flexion, rotation)
    got = forearm_rotation_deg(arm["lep"], arm["mep"], arm["spr"], arm["spu"])[0]
    assert got == pytest.approx(rotation, abs=1e-9)


def test_frames_are_right_handed_and_orthonormal():
    strn = RNG.normal(0, 50, (10, 3)) + [0, 60, -30]
    right, left = RNG.normal(0, 20, (10, 3)) + [200, 0, 0], RNG.normal(0, 20, (10, 3))
    arm = {k: v + RNG.normal(0, 5, (10, 3)) for k, v in _arm(40.0, 10.0).items()}
    for frame in (
        thorax_frame(strn, right, left),
        humerus_frame(arm["gth"], arm["lep"], arm["mep"]),
    ):
        np.testing.assert_allclose(
            np.swapaxes(frame, 1, 2) @ frame, np.broadcast_to(np.eye(3), frame.shape), atol=1e-12
        )
        np.testing.assert_allclose(np.linalg.det(frame), 1.0)


def test_crop_offset_recovers_a_planted_offset():
    t = np.arange(600) / 100
    full = np.exp(-((t - 2.5) ** 2) / 0.1) + 0.6 * np.exp(-((t - 4.0) ** 2) / 0.05)
    cropped = full[137:437] + RNG.normal(0, 0.01, 300)
    match = crop_offset(full, cropped)
    assert match.offset_frames == 137 and match.r > 0.99
    assert match.rmse == pytest.approx(0.01, rel=0.3) and match.margin > 5


def test_a_periodic_signal_gives_an_ambiguous_offset():
    full = np.sin(2 * np.pi * np.arange(800) / 100)
    match = crop_offset(full, full[250:450] + RNG.normal(0, 0.05, 200))
    assert match.offset_frames % 100 == 50 and match.margin < 1.5


def test_one_shipped_trial_aligns_and_agrees():
    key = ("ADL001", "D", 2)  # drinking: the forearm turns enough for the independent check
    row, aligned = align_trial(load_static()["ADL001"], load_markers()[key], load_angles()[key])
    assert row["speed_r"] > 0.95 and row["margin"] > 5
    assert row["speed_gain"] == pytest.approx(1.01, abs=0.02)  # mm per two frames
    assert abs(row["forearm_offset_frames"] - row["offset_frames"]) <= 1
    assert abs(row["elbow_offset_frames"] - row["offset_frames"]) <= 1
    assert row["cluster_rms_mm"] < 3
    r = aligned[["el_y", "el_x"]].corrwith(
        aligned[["elbow flexion-extension", "forearm pronation-supination"]].set_axis(
            ["el_y", "el_x"], axis=1
        )
    )
    assert r["el_y"] > 0.99 and r["el_x"] < -0.95  # the database's pronation is negative


def test_agreement_and_spread_recover_planted_signs_and_offsets():
    t = np.linspace(0, 6, 300)
    frames, crops = [], []
    for subject, sign, offset in (("S1", -1.0, 5.0), ("S2", -1.0, 15.0), ("S3", 1.0, 0.0)):
        el_x = 30 * np.sin(t)
        db = {"forearm pronation-supination": sign * el_x + offset}
        frames.append(
            pd.DataFrame({"el_x": el_x, **db, "subject": subject, "task": "D", "trial": 1})
        )
        crops.append({"subject": subject, "task": "D", "trial": 1, "ambiguous": False})
    aligned, crops = pd.concat(frames, ignore_index=True), pd.DataFrame(crops)
    table = agreement(crops, aligned, {"el_x": "forearm pronation-supination"})
    np.testing.assert_allclose(table["sign"], [-1, -1, 1])
    np.testing.assert_allclose(table["offset_deg"], [5, 15, 0], atol=1e-9)
    np.testing.assert_allclose(table["rmse_deg"], 0, atol=1e-9)
    spread = offset_spread(table, crops, aligned).iloc[0]
    assert spread["sign"] == -1 and spread["sign_outliers"] == "S3"
    assert spread["offset_mean_deg"] == pytest.approx(10) and spread[
        "rmse_common_offset_deg"
    ] == pytest.approx(5)
