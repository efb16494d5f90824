"""The plain recording CSV reader: good files and every bad-file case."""

import numpy as np
import pandas as pd
import pytest

from synergy_elbow.io import (
    RecordingError,
    load_recording,
    read_events,
    read_meta,
    write_recording,
)
from synergy_elbow.io.plain import check_cue_times


def _samples(n: int = 240) -> pd.DataFrame:
    t = np.arange(n) / 120
    return pd.DataFrame({"time_s": t, "sh_x": np.sin(t), "el_y": 40 + np.cos(t)})


def test_write_then_load_round_trips(tmp_path):
    path = tmp_path / "S01" / "d1.csv"
    events = pd.DataFrame(
        {"cue_on_s": [0.5], "cue_off_s": [np.nan], "target": [2], "repetition": [1]}
    )
    write_recording(path, _samples(), events=events, meta={"fs_hz": 120})
    back = load_recording(path)
    np.testing.assert_allclose(back.to_numpy(), _samples().to_numpy(), atol=1e-6)
    assert read_events(tmp_path / "S01" / "d1.events.csv")["target"].tolist() == [2]
    assert read_meta(tmp_path / "S01" / "d1.json") == {"fs_hz": 120}
    assert read_events(tmp_path / "none.events.csv") is None


def test_crlf_and_spaces_are_accepted(tmp_path):
    path = tmp_path / "r.csv"
    path.write_bytes(b"time_s, sh_x\r\n0.0, 1.0\r\n0.008333, 2.0\r\n\r\n")
    assert load_recording(path)["sh_x"].tolist() == [1.0, 2.0]


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("", r"r\.csv: empty file"),
        ("time_s,sh_x\n", "no data rows"),
        ("time_s,sh_x\n0,1\n0.0083", r"line 3: 1 fields, expected 2"),
        ("time_s,sh_x\n0,1\n0.0083,abc\n", r"line 3: column 'sh_x': 'abc' is not a number"),
        ("t,sh_x\n0,1\n", r"line 1: no time_s column"),
        ("time_s,elbow\n0,1\n", r"unknown columns \['elbow'\]"),
        ("time_s,sh_x\n0,1\n0,2\n", "not strictly increasing"),
        ("time_s,sh_x\n0,1\n0.01,2\n0.02,3\n", r"sampled at 100.00 Hz, expected 120 Hz"),
        (
            "time_s,el_x, el_x\n0,1,2\n",
            r"r\.csv, line 1: column 'el_x' appears twice in the header \(fields 2 and 3",
        ),
        ("time_s,el_x,el_x\n0,1,2\n", r"line 1: column 'el_x' appears twice"),
        (
            "time_s,sh_x,el_y\n0,1,2\n0.008333,3,400\n",
            r"r\.csv, line 3: column 'el_y': 400 is beyond \+-360 deg",
        ),
        ("time_s,sh_x\n0,1\n0.008333,-inf\n", r"line 3: column 'sh_x': -inf is beyond"),
        ("time_s,sh_x\n0,1\ninf,2\n", r"line 3: time_s is missing or not finite"),
    ],
)
def test_bad_files_name_file_line_and_problem(tmp_path, text, pattern):
    path = tmp_path / "r.csv"
    path.write_text(text)
    with pytest.raises(RecordingError, match=pattern):
        load_recording(path)


def test_missing_file(tmp_path):
    with pytest.raises(RecordingError, match="file not found"):
        load_recording(tmp_path / "gone.csv")


def test_recording_error_is_a_value_error():
    assert issubclass(RecordingError, ValueError)


def test_plain_csv_is_recognised_and_columns_can_be_chosen(tmp_path):
    from synergy_elbow.io import available_columns, recording_format

    path = tmp_path / "S01" / "d1.csv"
    write_recording(path, _samples())
    assert recording_format(path) == "plain"
    assert available_columns(path) == ["sh_x", "el_y"]
    df = load_recording(path, columns=["el_y"])
    assert list(df.columns) == ["time_s", "el_y"]
    assert df.attrs["format"] == "plain"


# --- cue events ----------------------------------------------------------------------------------

HEADER = "cue_on_s,cue_off_s,target,repetition\n"


@pytest.mark.parametrize(
    ("rows", "line", "pattern"),
    [
        (
            "1.0,2.0,3,1\n5.0,6.0,99,1\n",
            3,
            r"target 99 is not one of the protocol's targets \(1-8\)",
        ),
        ("1.0,2.0,4.7,1\n", 2, r"target 4\.7 is not a whole number"),
        ("1.0,2.0,3,1\n5.0,4.0,2,1\n", 3, r"cue_off_s 4 s is not after cue_on_s 5 s"),
        ("1.0,,3,1\n\n5.0,,x,1\n", 4, r"target: 'x' is not a number"),  # the blank line counts
        ("1.0,,,1\n", 2, r"target is missing"),
        ("-1.0,,3,1\n", 2, r"cue_on_s -1 is not a time >= 0 s"),
        ("1.0,,3,0\n", 2, r"repetition 0: repetitions count from 1"),
        ("1.0,,3,1.5\n", 2, r"repetition 1\.5 is not a whole number"),
    ],
)
def test_bad_events_name_the_file_and_the_line(tmp_path, rows, line, pattern):
    path = tmp_path / "s1.events.csv"
    path.write_text(HEADER + rows)
    with pytest.raises(RecordingError, match=rf"s1\.events\.csv, line {line}: {pattern}"):
        read_events(path, targets=range(1, 9))


def test_good_events_keep_their_lines_and_self_paced_cues(tmp_path):
    path = tmp_path / "s1.events.csv"
    path.write_text(HEADER + "1.0,,3,1\n\n4.5,6.0,8,1\n")
    events = read_events(path, targets=range(1, 9))
    assert events.index.tolist() == [2, 4]
    assert events["target"].tolist() == [3, 8] and events["cue_off_s"].isna().tolist() == [
        True,
        False,
    ]


def test_cues_outside_the_recording_name_the_events_file_line_and_clock(tmp_path):
    path = tmp_path / "s1.events.csv"
    path.write_text(HEADER + "1003.0,,3,1\n1029.0,,4,1\n")
    check_cue_times(path, read_events(path), time_s=(1000.0, 1030.0), source="s1.csv")
    path.write_text(HEADER + "1003.0,,3,1\n1.0,,4,1\n")  # the second from the first frame
    with pytest.raises(
        RecordingError,
        match=r"s1\.events\.csv, line 3: cue_on_s 1 s is before the first frame \(1000 s\) of "
        r"s1\.csv; cue times are on the recording's clock",
    ):
        check_cue_times(path, read_events(path), time_s=(1000.0, 1030.0), source="s1.csv")
    with pytest.raises(RecordingError, match=r"line 2: cue_on_s 1003 s is after the last frame"):
        check_cue_times(path, read_events(path), time_s=(0.0, 30.0), source="s1.csv")


def test_a_duplicated_column_fails_discovery_too(tmp_path):
    from synergy_elbow.io import available_columns

    path = tmp_path / "r.csv"
    path.write_text("time_s,sh_x,el_x, el_x\n0,1,2,3\n")
    with pytest.raises(RecordingError, match=r"r\.csv, line 1: column 'el_x' appears twice"):
        available_columns(path)
