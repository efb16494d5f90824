"""The BVH importer: known kinematics angles survive a BVH round trip, quirks, bad files."""

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from synergy_elbow.io import RecordingError, load_recording, recording_format
from synergy_elbow.io.angles import BVH_TO_THORAX, T_POSE, thorax_points
from synergy_elbow.io.bvh import read_bvh
from synergy_elbow.io.export import angles_to_bvh, bvh_text, pn_hierarchy
from synergy_elbow.io.skeleton import PERCEPTION_NEURON
from synergy_elbow.kinematics import ArmSegments, arm_points, shoulder_matrix

ANGLES = ("sh_x", "sh_y", "sh_z", "el_x", "el_y", "hd_x", "hd_y", "hd_z")


def _angles(n: int = 60, seed: int = 0) -> pd.DataFrame:
    """Random postures inside the reaching workspace (away from the 90 deg abduction lock)."""
    rng = np.random.default_rng(seed)
    lo = (-40, -20, -10, -60, 0, -30, -50, -20)
    hi = (40, 100, 70, 60, 130, 30, 50, 20)
    return pd.DataFrame({c: rng.uniform(a, b, n) for c, a, b in zip(ANGLES, lo, hi, strict=True)})


def _write(tmp_path, text: str, name: str = "r.bvh"):
    path = tmp_path / name
    path.write_bytes(text.encode())
    return path


def _trunk(n: int, seed: int = 1) -> Rotation:
    return Rotation.from_euler(
        "YXZ", np.random.default_rng(seed).uniform(-25, 25, (n, 3)), degrees=True
    )


# --- the mapping -------------------------------------------------------------------------------


def test_frame_mapping_is_a_proper_rotation_and_names_the_axes():
    M = BVH_TO_THORAX
    np.testing.assert_allclose(M @ M.T, np.eye(3))
    assert np.linalg.det(M) == pytest.approx(1.0)
    np.testing.assert_allclose(M @ [0, 0, 1], [1, 0, 0])  # facing +Z = anterior
    np.testing.assert_allclose(M @ [0, 1, 0], [0, 1, 0])  # Y up = superior
    np.testing.assert_allclose(M @ [-1, 0, 0], [0, 0, 1])  # -X = the character's right


def test_t_pose_is_90_degrees_of_abduction_palm_down():
    np.testing.assert_allclose(T_POSE @ [0, -1, 0], [0, 0, 1], atol=1e-12)  # arm lateral
    np.testing.assert_allclose(T_POSE @ [0, 0, -1], [0, -1, 0], atol=1e-12)  # palm down
    np.testing.assert_allclose(T_POSE, shoulder_matrix(0, 0, 90))


@pytest.mark.filterwarnings("ignore:Gimbal lock")
def test_t_pose_file_gives_90_abduction_and_zero_elsewhere(tmp_path):
    joints = pn_hierarchy()
    values = np.zeros((2, sum(len(j.channels) for j in joints.values())))
    values[:, 1] = 100.0  # hips height; every rotation zero: the T-pose
    df = load_recording(_write(tmp_path, bvh_text(joints, 1 / 120, values)))
    np.testing.assert_allclose(df["sh_z"], 90.0, atol=1e-9)
    np.testing.assert_allclose(df[["el_x", "el_y", "hd_x", "hd_y", "hd_z"]], 0.0, atol=1e-9)


# --- round trips -------------------------------------------------------------------------------


@pytest.mark.parametrize("order", ["YXZ", "ZXY", "XYZ"])
@pytest.mark.parametrize("displacement", [False, True])
def test_known_angles_are_recovered(tmp_path, order, displacement):
    a = _angles()
    clavicle = Rotation.from_euler("YXZ", [6, -4, 9], degrees=True)
    text = angles_to_bvh(
        a,
        frame_time_s=1 / 120,
        order=order,
        displacement=displacement,
        trunk=_trunk(len(a)),
        clavicle=clavicle,
    )
    df = load_recording(_write(tmp_path, text))
    assert list(df.columns) == ["time_s", *ANGLES]
    np.testing.assert_allclose(df[list(ANGLES)], a, atol=0.1)
    np.testing.assert_allclose(df[list(ANGLES)], a, atol=1e-4)  # 6-decimal file precision
    np.testing.assert_allclose(df["time_s"], np.arange(len(a)) / 120)


def test_mixed_channel_orders_per_joint(tmp_path):
    a = _angles(seed=3)
    orders = {"RightShoulder": "XYZ", "RightArm": "ZXY", "RightForeArm": "ZYX", "Head": "XZY"}
    text = angles_to_bvh(a, frame_time_s=1 / 120, order=orders, trunk=_trunk(len(a)))
    assert "CHANNELS 3 Zrotation Xrotation Yrotation" in text
    np.testing.assert_allclose(load_recording(_write(tmp_path, text))[list(ANGLES)], a, atol=1e-4)


def test_the_59_joint_skeleton_is_parsed(tmp_path):
    text = angles_to_bvh(_angles(5), frame_time_s=0.008)
    motion = read_bvh(_write(tmp_path, text))
    assert len(motion.joints) == 59 == len(PERCEPTION_NEURON)
    assert {
        "Hips",
        "RightShoulder",
        "RightArm",
        "RightForeArm",
        "RightHand",
        "Neck",
        "Head",
        "RightInHandIndex",
        "LeftHandPinky3",
    } <= set(motion.joints)
    assert motion.values.shape == (5, 6 + 58 * 3)
    assert motion.frame_time_s == 0.008


def test_forward_kinematics_matches_the_file_and_kinematics(tmp_path):
    a = _angles(seed=5)
    trunk = _trunk(len(a), seed=6)
    text = angles_to_bvh(a, frame_time_s=1 / 120, trunk=trunk, displacement=True)
    path = _write(tmp_path, text)
    motion = read_bvh(path)
    # positions implied by the file: hand = arm + G_arm (forearm offset) + G_fore (hand offset)
    joints = pn_hierarchy()
    g_arm, g_fore = motion.global_rotation("RightArm"), motion.global_rotation("RightForeArm")
    hand = (
        motion.position("RightArm")
        + g_arm.apply(joints["RightForeArm"].offset)
        + g_fore.apply(joints["RightHand"].offset)
    )
    np.testing.assert_allclose(motion.position("RightHand"), hand, atol=1e-6)
    np.testing.assert_allclose(motion.position("Hips"), np.tile([0, 100, 0], (len(a), 1)))
    # the fingertip of the parsed skeleton is where kinematics puts it for the same angles
    seg = load_recording(path).attrs["segments"]
    segments = ArmSegments(
        seg["upper_arm_m"], seg["forearm_m"], seg["hand_m"], tuple(seg["shoulder"])
    )
    tip = (
        thorax_points(
            motion.global_rotation("Spine3"),
            motion.position("Spine3"),
            motion.end_position("RightHandMiddle3"),
        )
        * 0.01
    )
    expected = arm_points({c: a[c].to_numpy() for c in a.columns}, segments)
    np.testing.assert_allclose(tip, expected["fingertip"], atol=1e-5)
    elbow = (
        thorax_points(
            motion.global_rotation("Spine3"),
            motion.position("Spine3"),
            motion.position("RightForeArm"),
        )
        * 0.01
    )
    np.testing.assert_allclose(elbow, expected["elbow"], atol=1e-5)


# --- quirks ------------------------------------------------------------------------------------


def test_crlf_tabs_and_blank_lines(tmp_path):
    a = _angles(8)
    text = angles_to_bvh(a, frame_time_s=1 / 120, newline="\r\n").replace(" ", "\t")
    text = text.replace("MOTION\r\n", "MOTION\r\n\r\n  \r\n").replace("\tSite", " Site")
    text = text.replace("End\tSite", "End Site").replace("Frame\tTime:", "Frame Time:")
    text = text + "\r\n\r\n"
    df = load_recording(_write(tmp_path, text))
    np.testing.assert_allclose(df[list(ANGLES)], a, atol=1e-4)


def test_content_not_extension_decides(tmp_path):
    text = angles_to_bvh(_angles(4), frame_time_s=1 / 120)
    path = _write(tmp_path, text, "export.csv")
    assert recording_format(path) == "bvh"
    assert len(load_recording(path)) == 4


def test_125_hz_is_resampled_to_120_and_a_sine_survives(tmp_path):
    fs_in, f = 125.0, 1.5
    t = np.arange(int(6 * fs_in)) / fs_in
    a = pd.DataFrame({c: np.zeros_like(t) for c in ANGLES})
    a["sh_y"] = 40 + 30 * np.sin(2 * np.pi * f * t)
    a["el_y"] = 60 + 20 * np.cos(2 * np.pi * f * t)
    path = _write(tmp_path, angles_to_bvh(a, frame_time_s=0.008))
    for method in ("poly", "slerp", "linear"):
        df = load_recording(path, resample=method)
        assert df.attrs["source_fs_hz"] == pytest.approx(125.0)
        np.testing.assert_allclose(np.diff(df["time_s"]), 1 / 120)
        assert df["time_s"].iloc[-1] <= t[-1] + 1e-9
        tt = df["time_s"].to_numpy()
        inner = (tt > 0.2) & (tt < tt[-1] - 0.2)
        want_sh = 40 + 30 * np.sin(2 * np.pi * f * tt)
        want_el = 60 + 20 * np.cos(2 * np.pi * f * tt)
        np.testing.assert_allclose(df["sh_y"][inner], want_sh[inner], atol=0.05)
        np.testing.assert_allclose(df["el_y"][inner], want_el[inner], atol=0.05)
        np.testing.assert_allclose(df["sh_y"], want_sh, atol=1.0)  # ends: no ringing to 0


def test_other_skeleton_by_joint_names(tmp_path):
    a = _angles(6)
    text = angles_to_bvh(a, frame_time_s=1 / 120)
    for old, new in (
        ("Spine3", "Chest"),
        ("RightArm", "R_UpperArm"),
        ("RightForeArm", "R_LowerArm"),
        ("Head", "Skull"),
    ):
        text = text.replace(f"JOINT {old}\n", f"JOINT {new}\n")
    path = _write(tmp_path, text)
    with pytest.raises(RecordingError, match=r"r\.bvh: missing joint 'Spine3'"):
        load_recording(path)
    df = load_recording(
        path,
        trunk_joint="Chest",
        upper_arm_joint="R_UpperArm",
        forearm_joint="R_LowerArm",
        head_joint="Skull",
    )
    np.testing.assert_allclose(df[list(ANGLES)], a, atol=1e-4)
    assert "hd_x" not in load_recording(
        path, trunk_joint="Chest", upper_arm_joint="R_UpperArm", forearm_joint="R_LowerArm"
    )


# --- bad files ---------------------------------------------------------------------------------


def _good(n: int = 3) -> str:
    return angles_to_bvh(_angles(n), frame_time_s=1 / 120)


def _frame_line(text: str, k: int) -> int:
    return text.split("\n").index(text.split("\n")[-2 - k]) + 1


BAD = {
    "empty": (lambda t: "", r"r\.bvh: empty file"),
    "blank": (lambda t: "\n \n", r"r\.bvh: empty file"),
    "not bvh": (lambda t: "hello\n", r"r\.bvh, line 1: not a BVH file"),
    "no motion": (lambda t: t[: t.index("MOTION")], r"truncated file: no MOTION block"),
    "no frames line": (
        lambda t: t[: t.index("Frames:")],
        r"truncated MOTION block: no 'Frames:' line",
    ),
    "frames wrong": (lambda t: t.replace("Frames: 3", "Frames: three"), "is not a whole number"),
    "truncated frames": (
        lambda t: "\n".join(t.split("\n")[:-2]) + "\n",
        r"line \d+: truncated MOTION block: 'Frames: 3' \(line \d+\) but only 2 frame lines",
    ),
    "zero frame time": (
        lambda t: t.replace("Frame Time: 0.008333", "Frame Time: 0"),
        r"line \d+: Frame Time: 0, expected a positive time",
    ),
    "negative frame time": (
        lambda t: t.replace("Frame Time: 0.008333", "Frame Time: -0.008"),
        r"Frame Time: -0.008, expected a positive",
    ),
    "frame time too small": (
        lambda t: t.replace("Frame Time: 0.008333", "Frame Time: 1e-9"),
        r"r\.bvh, line \d+: Frame Time: 1e-9 s is a rate of 1e\+09 Hz, outside 1-10000 Hz",
    ),
    "frame time too large": (
        lambda t: t.replace("Frame Time: 0.008333", "Frame Time: 2"),
        r"line \d+: Frame Time: 2 s is a rate of 0\.5 Hz, outside 1-10000 Hz",
    ),
    "huge rotation": (
        lambda t: t[: t.rstrip("\n").rindex(" ")] + " 1e308\n",
        r"line \d+: LeftHandPinky3\.Zrotation: 1e\+308 is beyond \+-10000 deg",
    ),
    "short frame": (
        lambda t: t[: t.rstrip("\n").rindex(" ")] + "\n",
        r"line \d+: 179 values on the frame, expected 180",
    ),
    "non numeric": (
        lambda t: t[: t.rstrip("\n").rindex(" ")] + " abc\n",
        r"line \d+: LeftHandPinky3\.Zrotation: 'abc' is not a number",
    ),
    "nan": (lambda t: t[: t.rstrip("\n").rindex(" ")] + " nan\n", "is not a finite number"),
    "duplicate joint": (
        lambda t: t.replace("JOINT LeftHand\n", "JOINT RightHand\n"),
        r"line \d+: duplicated joint name 'RightHand' \(first on line \d+\)",
    ),
    "unknown channel": (
        lambda t: t.replace(
            "CHANNELS 3 Yrotation Xrotation Zrotation",
            "CHANNELS 3 Yrotation Xrotation Wrotation",
            1,
        ),
        r"unknown channel 'Wrotation'",
    ),
    "bad offset": (lambda t: t.replace("OFFSET", "OFFSET x", 1), "OFFSET value: 'x'"),
    "missing joint": (
        lambda t: t.replace("JOINT RightForeArm\n", "JOINT RightElbow\n"),
        r"missing joint 'RightForeArm'",
    ),
    "unbalanced": (lambda t: t.replace("}\nMOTION", "MOTION"), "unexpected end of the hierarchy"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_name_the_file_and_line(tmp_path, case):
    edit, pattern = BAD[case]
    path = _write(tmp_path, edit(_good()))
    with pytest.raises(RecordingError, match=pattern):
        load_recording(path)


def test_the_line_number_is_the_offending_line(tmp_path):
    text = _good()
    lines = text.split("\n")
    lines[-3] = lines[-3].replace(lines[-3].split()[10], "1e", 1)  # second frame
    path = _write(tmp_path, "\n".join(lines))
    with pytest.raises(RecordingError, match=rf"r\.bvh, line {len(lines) - 2}: "):
        load_recording(path)


def test_missing_file(tmp_path):
    with pytest.raises(RecordingError, match="file not found"):
        load_recording(tmp_path / "gone.bvh")


def test_unknown_option_is_a_type_error(tmp_path):
    with pytest.raises(TypeError, match="unknown options"):
        load_recording(_write(tmp_path, _good()), trunk="Spine3")


# --- arm labels ------------------------------------------------------------------------------


def _mirrored_labels(text: str) -> str:
    """The same file with every Left and Right label swapped (the arms' geometry kept)."""
    return text.replace("Right", "\0").replace("Left", "Right").replace("\0", "Left")


@pytest.mark.filterwarnings("ignore:Gimbal lock")
def test_swapped_arm_labels_are_caught_in_the_rest_pose(tmp_path):
    from synergy_elbow.io import available_columns

    good = angles_to_bvh(_angles(6), frame_time_s=1 / 120)
    path = _write(tmp_path, _mirrored_labels(good))
    lines = [t.strip() for t in _mirrored_labels(good).split("\n")]
    line = lines.index("JOINT RightArm") + 1
    pattern = (
        rf"r\.bvh, line {line}: joint 'RightArm' \(data\.importer\.upper_arm_joint\) sits on "
        r"the body's left in the rest pose: the OFFSETs from 'Spine3' to it sum to X = \+18.*"
        r"The Left/Right arm labels look swapped.*data\.importer\.check_arm_side: false"
    )
    with pytest.raises(RecordingError, match=pattern):
        load_recording(path)
    with pytest.raises(RecordingError, match=pattern):
        available_columns(path)  # discovery: the dry run fails already
    assert list(load_recording(path, check_arm_side=False).columns) == ["time_s", *ANGLES]
    assert available_columns(_write(tmp_path, good, "ok.bvh")) == list(ANGLES)
