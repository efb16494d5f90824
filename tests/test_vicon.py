"""Vicon Nexus trajectory exports (synergy_elbow.io.read_vicon_markers)."""

from pathlib import Path

import numpy as np
import pytest

from synergy_elbow.io import RecordingError, read_vicon_markers
from synergy_elbow.io.ue_adl import load_markers

MARKERS = ("RSHO1", "RLAR2", "STRN")


def vicon_text(subject: str, frames: np.ndarray, xyz_mm: np.ndarray, rate: str = "100") -> str:
    """An export in Nexus's layout: five header lines, then Frame, Sub Frame, X, Y, Z..."""
    lines = [
        "Trajectories",
        rate,
        ",," + ",,,".join(f"{subject}:{m}" for m in MARKERS) + ",,",
        "Frame,Sub Frame," + ",".join("XYZ" * len(MARKERS)),
        ",," + ",".join(["mm"] * 3 * len(MARKERS)),
    ]
    for f, row in zip(frames, xyz_mm, strict=True):
        cells = ["" if np.isnan(v) else f"{v:.6f}" for v in row]
        lines.append(f"{f},0," + ",".join(cells))
    return "\ufeff" + "\n".join(lines) + "\n\n"


@pytest.fixture(scope="module")
def trial():
    return load_markers()[("ADL015", "A", 2)]  # one of the exports starting after frame 1


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_positions_in_metres_on_the_capture_clock_with_gaps(tmp_path, trial):
    columns = [f"{m}_{a}" for m in MARKERS for a in "XYZ"]
    xyz = trial[columns].to_numpy().copy()
    xyz[3, 4:6] = np.nan  # RLAR2 Y and Z not seen on one frame
    frames = trial["Frame"].to_numpy()
    df = read_vicon_markers(write(tmp_path / "t.csv", vicon_text("ADL015", frames, xyz)))
    assert list(df.columns) == ["time_s", "frame", *columns]
    assert df.attrs == {"format": "vicon", "source_fs_hz": 100.0, "subject": "ADL015"}
    np.testing.assert_allclose(df["time_s"], trial["time_s"])
    assert df["time_s"].iloc[0] > 0  # frame 1 is 0 s: a late export keeps the clock
    np.testing.assert_allclose(df[columns].to_numpy(), xyz / 1000, atol=1e-12)
    assert df[["RLAR2_Y", "RLAR2_Z"]].iloc[3].isna().all() and not df.iloc[4].isna().any()


def good_lines() -> list[str]:
    frames, xyz = np.arange(1, 4), np.ones((3, 9))
    return vicon_text("S", frames, xyz).lstrip("\ufeff").splitlines()


def replaced(number: int, line: str) -> str:
    lines = good_lines()
    lines[number - 1] = line
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (replaced(1, "Devices"), r"t\.csv, line 1: not a Vicon Nexus 'Trajectories' export"),
        (replaced(2, "fast"), r"t\.csv, line 2: rate 'fast' is not a number"),
        (replaced(3, ",,,,"), r"t\.csv, line 3: no marker labels"),
        (replaced(4, "X,Y,Z"), r"t\.csv, line 4: expected 'Frame,Sub Frame"),
        (replaced(5, ",," + ",".join(["in"] * 9)), r"t\.csv, line 5: S:RSHO1 X: unit 'in'"),
        (replaced(7, "2,0,1,1,1,1,x,1,1,1,1"), r"t\.csv, line 7: S:RLAR2 Y: 'x' is not a num"),
        (replaced(7, "2,0,1,1"), r"t\.csv, line 7: 4 values, expected 11"),
        (replaced(8, "9,0" + ",1" * 9), r"t\.csv: frame numbers are not consecutive"),
        (replaced(6, "1,5" + ",1" * 9), r"t\.csv, line 6: a Sub Frame other than 0"),
    ],
)
def test_a_bad_export_names_the_file_and_the_line(tmp_path, text, message):
    with pytest.raises(RecordingError, match=message):
        read_vicon_markers(write(tmp_path / "t.csv", text))


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(RecordingError, match=r"none\.csv: file not found"):
        read_vicon_markers(tmp_path / "none.csv")
