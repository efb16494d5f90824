"""The Axis Neuron joint-angle CSV reader: same angles as the BVH, quirks and bad files."""

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from synergy_elbow.io import (
    RecordingError,
    available_columns,
    load_recording,
    recording_format,
)
from synergy_elbow.io.export import motion_values, pn_hierarchy, pn_rotations

ANGLES = ("sh_x", "sh_y", "sh_z", "el_x", "el_y", "hd_x", "hd_y", "hd_z")
CHAIN = (
    "Hips",
    "Spine",
    "Spine1",
    "Spine2",
    "Spine3",
    "Neck",
    "Head",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
)


def _angles(n: int = 40, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    lo = (-40, -20, -10, -60, 0, -30, -50, -20)
    hi = (40, 100, 70, 60, 130, 30, 50, 20)
    return pd.DataFrame({c: rng.uniform(a, b, n) for c, a, b in zip(ANGLES, lo, hi, strict=True)})


def _table(
    a: pd.DataFrame,
    *,
    fs_hz: float = 120.0,
    style: str = "rotation",
    joints=CHAIN,
    order: str = "YXZ",
) -> pd.DataFrame:
    """An Axis Neuron-style CSV: the BVH channel values of each joint as named columns."""
    hierarchy = pn_hierarchy(order=order)
    trunk = Rotation.from_euler("YXZ", [10, -5, 3], degrees=True)
    values = motion_values(hierarchy, pn_rotations(a, trunk=trunk))
    out = {"Time": np.arange(len(a)) / fs_hz}
    for name in joints:
        j = hierarchy[name]
        for i, channel in enumerate(j.channels):
            axis, kind = channel[0], channel[1:]
            if kind == "position":
                out[f"{name}-{axis}position"] = values[:, j.first + i]
            else:
                out[f"{name}-{axis}{'rotation' if style == 'rotation' else ''}"] = values[
                    :, j.first + i
                ]
    return pd.DataFrame(out)


def _write(tmp_path, table: pd.DataFrame, name: str = "a.csv", sep: str = ",", crlf=False):
    path = tmp_path / name
    text = table.to_csv(index=False, sep=sep, float_format="%.6f")
    path.write_bytes(text.replace("\n", "\r\n" if crlf else "\n").encode())
    return path


@pytest.mark.parametrize("style", ["rotation", "bare"])
def test_angles_are_recovered(tmp_path, style):
    a = _angles()
    path = _write(tmp_path, _table(a, style=style))
    assert recording_format(path) == "axis_csv"
    df = load_recording(path)
    assert df.attrs["format"] == "axis_csv"
    np.testing.assert_allclose(df[list(ANGLES)], a, atol=1e-4)
    assert available_columns(path) == list(ANGLES)


def test_tabs_crlf_and_another_euler_order(tmp_path):
    a = _angles(seed=2)
    path = _write(tmp_path, _table(a, order="ZXY"), sep="\t", crlf=True)
    np.testing.assert_allclose(load_recording(path)[list(ANGLES)], a, atol=1e-4)


def test_only_the_needed_chain_is_required_and_head_is_optional(tmp_path):
    a = _angles(seed=3)
    arm = ("Spine3", "RightShoulder", "RightArm", "RightForeArm")
    df = load_recording(_write(tmp_path, _table(a, joints=arm)))
    assert list(df.columns) == ["time_s", "sh_x", "sh_y", "sh_z", "el_x", "el_y"]
    np.testing.assert_allclose(
        df[["sh_x", "sh_y", "sh_z", "el_x", "el_y"]],
        a[["sh_x", "sh_y", "sh_z", "el_x", "el_y"]],
        atol=1e-4,
    )


def test_125_hz_csv_is_resampled(tmp_path):
    t = np.arange(500) / 125.0
    a = pd.DataFrame({c: np.zeros_like(t) for c in ANGLES})
    a["sh_y"] = 30 + 20 * np.sin(2 * np.pi * 1.0 * t)
    df = load_recording(_write(tmp_path, _table(a, fs_hz=125.0)))
    np.testing.assert_allclose(np.diff(df["time_s"]), 1 / 120)
    inner = slice(24, -24)
    want = 30 + 20 * np.sin(2 * np.pi * df["time_s"].to_numpy())
    np.testing.assert_allclose(df["sh_y"].to_numpy()[inner], want[inner], atol=0.05)


def test_a_missing_value_stays_a_short_gap(tmp_path):
    table = _table(_angles(80))
    table.loc[30, "RightArm-Xrotation"] = np.nan
    df = load_recording(_write(tmp_path, table))
    assert df["sh_x"].isna().sum() == 1 and np.isnan(df["sh_x"].iloc[30])


def _bad(table: pd.DataFrame, tmp_path, pattern: str, text_edit=None):
    path = _write(tmp_path, table)
    if text_edit:
        path.write_text(text_edit(path.read_text()))
    with pytest.raises(RecordingError, match=pattern):
        load_recording(path)


def _set_field(text: str, line: int, column: str, value: str) -> str:
    lines = text.split("\n")
    fields = lines[line - 1].split(",")
    fields[lines[0].split(",").index(column)] = value
    lines[line - 1] = ",".join(fields)
    return "\n".join(lines)


def test_bad_files(tmp_path):
    good = _table(_angles(5))
    _bad(
        good,
        tmp_path,
        r"a\.csv, line 4: column 'RightArm-Yrotation': 'x' is not a number",
        lambda t: _set_field(t, 4, "RightArm-Yrotation", "x"),
    )
    _bad(
        good,
        tmp_path,
        r"a\.csv, line 3: \d+ fields, expected",
        lambda t: t.replace(t.split("\n")[2], t.split("\n")[2].rsplit(",", 1)[0]),
    )
    _bad(good.drop(columns="Time"), tmp_path, r"line 1: expected one time column")
    _bad(
        good.rename(columns={"RightArm-Xrotation": "Tail-Xrotation"}),
        tmp_path,
        r"line 1: column 'Tail-Xrotation': unknown joint 'Tail'",
    )
    _bad(
        good.drop(columns="RightArm-Zrotation"),
        tmp_path,
        r"joint 'RightArm' has rotation columns for \['X', 'Y'\], expected X, Y and Z",
    )
    _bad(
        good.drop(columns=[c for c in good.columns if c.startswith("RightForeArm")]),
        tmp_path,
        r"missing joint 'RightForeArm' \(config data.importer.forearm_joint\)",
    )
    _bad(
        good.drop(columns=[c for c in good.columns if c.startswith("RightShoulder")]),
        tmp_path,
        r"missing joint 'RightShoulder' on the chain from 'Spine3' to 'RightArm'",
    )
    _bad(
        good.assign(Time=[0, 0.1, 0.1, 0.2, 0.3]),
        tmp_path,
        r"line 4: time is not strictly increasing",
    )
    _bad(
        good.assign(Time=[0, 0.008, 0.016, 0.04, 0.048]), tmp_path, r"line 5: irregular frame time"
    )
    _bad(good.iloc[:0], tmp_path, r"no data rows")
    _bad(
        good.assign(**{"Hips-Wrotation": 0.0}),
        tmp_path,
        r"column 'Hips-Wrotation' is neither the time nor",
    )
    _bad(
        good,
        tmp_path,
        r"a\.csv, line 3: column 'RightArm-Yrotation': 1e\+308 is beyond \+-10000 deg",
        lambda t: _set_field(t, 3, "RightArm-Yrotation", "1e308"),
    )
    _bad(
        good,
        tmp_path,
        r"a\.csv, line 1: column 'RightArm-Yrotation' appears twice in the header",
        lambda t: t.replace("RightArm-Zrotation", " RightArm-Yrotation", 1),
    )
    _bad(
        good.assign(Time=np.arange(5) * 1e-5),
        tmp_path,
        r"a\.csv: the median time step 1e-05 s is a rate of 100000 Hz, outside 1-10000 Hz",
    )
    path = tmp_path / "e.csv"
    path.write_text("")
    with pytest.raises(RecordingError, match=r"e\.csv: empty file"):
        load_recording(path)


@pytest.mark.parametrize(
    ("column", "expected"),
    [
        ("RightArm-Yrotation", ("RightArm", "Y", "rotation")),
        ("RightArm-Y", ("RightArm", "Y", "rotation")),
        ("Rotation:RightArm-z", ("RightArm", "Z", "rotation")),
        ("Hips-Xposition", ("Hips", "X", "position")),
        ("Displacement(m):RightArm-X", ("RightArm", "X", "position")),
        ("Skeleton Quaternion:RightArm-X", None),
        ("Velocity:RightArm-X", None),
        ("RightArm-W", None),
        ("sh_x", None),
    ],
)
def test_column_names(column, expected):
    from synergy_elbow.io.axis_csv import channel_of

    assert channel_of(column) == expected
