"""Angle conventions: decompositions invert the compositions and every sign is anatomical."""

import numpy as np
import pytest

from synergy_elbow import kinematics as k
from synergy_elbow.angles import ARM_ANGLES

SEG = k.ArmSegments(upper_arm_m=0.30, forearm_m=0.25, hand_m=0.18)


def _tip(**angles):
    full = {"sh_x": 0.0, "sh_y": 0.0, "sh_z": 0.0, "el_x": 0.0, "el_y": 0.0, **angles}
    return k.fingertip(full, SEG)


def test_decompositions_invert_compositions():
    rng = np.random.default_rng(1)
    sh = rng.uniform(-80, 80, (200, 3))
    np.testing.assert_allclose(k.shoulder_angles(k.shoulder_matrix(*sh.T)), sh, atol=1e-9)
    el = rng.uniform([-85, 0], [85, 150], (200, 2))
    np.testing.assert_allclose(k.elbow_angles(k.elbow_matrix(*el.T)), el, atol=1e-9)
    hd = rng.uniform(-60, 60, (200, 3))
    np.testing.assert_allclose(k.head_angles(k.head_matrix(*hd.T)), hd, atol=1e-9)


def test_zero_posture_hangs_straight_down():
    np.testing.assert_allclose(_tip(), [0, -SEG.reach_m, 0], atol=1e-12)


@pytest.mark.parametrize(
    ("angles", "direction"),
    [
        ({"sh_y": 90}, [1, 0, 0]),  # flexion: forward
        ({"sh_z": 90}, [0, 0, 1]),  # abduction: to the right, away from the body
        ({"el_y": 90}, [1, 0, 0]),  # elbow flexion brings the forearm forward
    ],
)
def test_signs_are_anatomical(angles, direction):
    tip = _tip(**angles)
    assert np.dot(tip, direction) > 0.4


def test_internal_rotation_turns_the_forearm_inwards():
    assert _tip(el_y=90, sh_x=30)[2] < 0 < _tip(el_y=90, sh_x=-30)[2]


def test_pronation_turns_the_palm_down():
    r_fore = k.shoulder_matrix(0, 0, 0) @ k.elbow_matrix(80, 90)
    palm_normal = r_fore[0] @ [0, 0, -1] if r_fore.ndim == 3 else r_fore @ [0, 0, -1]
    assert palm_normal[1] < -0.9


def test_segment_lengths_are_kept_in_any_posture():
    rng = np.random.default_rng(2)
    angles = {n: rng.uniform(-60, 60, 50) for n in ARM_ANGLES}
    points = k.arm_points(angles, SEG)
    upper = np.linalg.norm(points["elbow"] - points["shoulder"], axis=-1)
    np.testing.assert_allclose(upper, SEG.upper_arm_m)
    np.testing.assert_allclose(
        np.linalg.norm(points["fingertip"] - points["wrist"], axis=-1), SEG.hand_m
    )
