"""The shipped UE_ADLdatabase (resources/ue_adl/) and its reader (synergy_elbow.io.ue_adl)."""

import os
import runpy
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from synergy_elbow.io import RecordingError
from synergy_elbow.io.ue_adl import (
    DEFAULT_FOLDER,
    MARKER_FILES,
    SOURCE_COMMIT,
    load_angles,
    load_markers,
    load_static,
    load_subjects,
)

SHIPPED = ("angles.parquet", *MARKER_FILES, "static.parquet", "subjects.csv")
SUBJECTS = {f"ADL{n:03d}" for n in range(1, 17)}
KEYS = {(s, t, k) for s in SUBJECTS for t in "ACDF" for k in range(1, 6)}


def test_shipped_files_fit_the_budget_with_licence_and_citation():
    sizes = [(DEFAULT_FOLDER / name).stat().st_size for name in SHIPPED]
    assert sum(sizes) <= 10_000_000 and max(sizes) <= 5_000_000  # a tracked file: 5 MB
    assert "Copyright (c) 2021 MiaH-kin" in (DEFAULT_FOLDER / "LICENSE").read_text()
    assert SOURCE_COMMIT in (DEFAULT_FOLDER / "README.md").read_text()


def test_angles_hold_every_right_arm_trial_at_100_hz():
    trials = load_angles()
    assert set(trials) == KEYS
    assert sum(len(t) for t in trials.values()) == 94_356
    one = trials[("ADL001", "F", 1)]
    assert len(one) == 115
    np.testing.assert_allclose(np.diff(one["time_s"]), 0.01)
    assert one["time_s"].iloc[0] == 0.0
    # the first row of ADL001FR1angles.csv, to the shipped step (0.0001)
    assert one["elbow flexion-extension"].iloc[0] == pytest.approx(79.294978, abs=5e-5)
    assert not any(t.isna().any().any() for t in trials.values())


def test_markers_hold_every_right_arm_trial_in_mm():
    trials = load_markers()
    assert set(trials) == KEYS
    assert sum(len(t) for t in trials.values()) == 178_462
    one = trials[("ADL001", "F", 1)]
    assert len(one) == 339 and one["Frame"].iloc[0] == 1
    # frame 1 of ADL001FR1.csv, to the shipped step (0.1 mm)
    assert one["RSHO1_X"].iloc[0] == pytest.approx(129.567566, abs=0.05)
    # ADL010AR2.csv's export starts at Vicon frame 2: time_s keeps the capture's clock
    late = trials[("ADL010", "A", 2)]
    assert late["Frame"].iloc[0] == 2 and late["time_s"].iloc[0] == pytest.approx(0.01)


def test_static_trials_hold_the_landmarks_of_every_subject():
    trials = load_static()
    assert set(trials) == SUBJECTS
    assert sum(len(t) for t in trials.values()) == 2_538
    one = trials["ADL001"]
    assert one["Frame"].iloc[0] == 41 and one["time_s"].iloc[0] == pytest.approx(0.40)
    np.testing.assert_allclose(np.diff(one["time_s"]), 0.01)
    landmarks = [f"R{m}_{a}" for m in ("GTH", "LEP", "MEP", "SPR", "SPU") for a in "XYZ"]
    assert not any(t[landmarks].isna().any().any() for t in trials.values())


def test_a_missing_static_file_is_named(tmp_path):
    with pytest.raises(RecordingError, match=r"static\.parquet: missing"):
        load_static(tmp_path)


def test_subjects_are_the_16_recorded():
    subjects = load_subjects()
    assert set(subjects["Participant"]) == SUBJECTS
    assert subjects.loc[subjects["Participant"] == "ADL001", "Age"].item() == 23


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(RecordingError, match=r"angles\.parquet: missing"):
        load_angles(tmp_path)


def test_a_column_without_step_is_named(tmp_path):
    table = pa.table({"subject": ["ADL001"], "task": ["F"], "trial": [1], "frame": [0]})
    table = table.append_column("Scap_X", pa.array([1.5]))
    meta = {b"source_commit": SOURCE_COMMIT.encode()}
    pq.write_table(table.replace_schema_metadata(meta), tmp_path / "angles.parquet")
    with pytest.raises(RecordingError, match=r"angles\.parquet: column 'Scap_X' is not fixed"):
        load_angles(tmp_path)


def test_another_source_commit_is_refused(tmp_path):
    table = pa.table({"subject": ["ADL001"], "task": ["F"], "trial": [1], "Frame": [1]})
    pq.write_table(table, tmp_path / "markers_reaching.parquet")
    with pytest.raises(RecordingError, match=r"markers_reaching\.parquet: source_commit ''"):
        load_markers(tmp_path)


def test_a_trial_in_the_wrong_marker_file_is_named(tmp_path):
    meta = {b"source_commit": SOURCE_COMMIT.encode()}
    for name, task in (("markers_reaching.parquet", "C"), ("markers_daily.parquet", "D")):
        table = pa.table({"subject": ["ADL001"], "task": [task], "trial": [1], "Frame": [1]})
        pq.write_table(table.replace_schema_metadata(meta), tmp_path / name)
    with pytest.raises(RecordingError, match=r"markers_reaching\.parquet: tasks \['C'\]"):
        load_markers(tmp_path)


@pytest.mark.skipif(
    not os.environ.get("UE_ADL_SOURCE"),
    reason="UE_ADL_SOURCE names no checkout of UE_ADLdatabase (CI has no network)",
)
def test_rebuild_reproduces_the_shipped_files(tmp_path):
    rebuild = runpy.run_path(str(DEFAULT_FOLDER / "rebuild.py"), run_name="t")["rebuild"]
    written = rebuild(Path(os.environ["UE_ADL_SOURCE"]), tmp_path)
    assert sorted(p.name for p in written) == sorted(SHIPPED)
    for name in SHIPPED:
        assert (tmp_path / name).read_bytes() == (DEFAULT_FOLDER / name).read_bytes(), name
