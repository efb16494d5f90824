"""The shipped UE_ADLdatabase (``resources/ue_adl/``): per-trial frames at 100 Hz.

The files hold fixed-point integers with a ``step`` and a ``unit`` in each value column's
Parquet field metadata (``resources/ue_adl/README.md``); these readers scale them back to
float64 in the original units and names (degrees, mm) and add ``time_s``. The angle names
are the source's, not SPEC §2's. Every bad file raises :class:`RecordingError` naming it.
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from synergy_elbow.io.plain import RecordingError

RATE_HZ = 100.0
SOURCE_COMMIT = "d196e59b49d60e57e6ae2199bc6a266a804aac10"
DEFAULT_FOLDER = Path(__file__).resolve().parents[3] / "resources" / "ue_adl"
TRIAL_KEYS = ("subject", "task", "trial")
MARKER_FILES = {"markers_reaching.parquet": ("A", "F"), "markers_daily.parquet": ("C", "D")}
"""The right-arm trials' markers in two files by task (each under the 5 MB a tracked file
may hold): reaching across and forward, and combing and drinking."""
TrialKey = tuple[str, str, int]
SPEC_MAPPING = {
    "el_y": "elbow flexion-extension",
    "el_x": "forearm pronation-supination",
    "sh_x": "Shoulder internal-external rotation",
    "sh_y": "Shoulder flexion-extension",
    "sh_z": "Shoulder horiz abd-adduction",
}
"""SPEC §2 angle -> the database column compared with it (``docs/real_people.md``: the
elbow's signs and offsets measured there; the shoulder columns in their own convention)."""


def read_fixed_point(path: Path, keys: tuple[str, ...], frame: str) -> pd.DataFrame:
    """One shipped Parquet file as float64 values in their units, keys and frame as stored."""
    if not path.is_file():
        raise RecordingError(f"{path}: missing (the shipped UE_ADLdatabase files)")
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as err:
        raise RecordingError(f"{path}: not a readable Parquet file ({err})") from None
    meta = table.schema.metadata or {}
    commit = meta.get(b"source_commit", b"").decode()
    if commit != SOURCE_COMMIT:
        raise RecordingError(f"{path}: source_commit {commit!r}, expected {SOURCE_COMMIT}")
    missing = [k for k in (*keys, frame) if k not in table.column_names]
    if missing:
        raise RecordingError(f"{path}: missing column(s) {', '.join(missing)}")
    columns = {k: table.column(k).to_numpy() for k in (*keys, frame)}
    for f in table.schema:
        if f.name in columns:
            continue
        step = (f.metadata or {}).get(b"step")
        if step is None or not pa.types.is_integer(f.type):
            raise RecordingError(f"{path}: column {f.name!r} is not fixed point with a step")
        ints = table.column(f.name).to_numpy(zero_copy_only=False)
        columns[f.name] = np.asarray(ints, dtype=np.float64) * float(step)
    return pd.DataFrame(columns)


def split_trials(df: pd.DataFrame, frame: str, first: int, path: Path) -> dict:
    """Per-trial frames with ``time_s`` (frame number ``first`` at 0 s), checked consecutive.

    Nine marker exports start after Vicon frame 1 (frame 2-11): their ``time_s`` starts
    there too, on the capture's clock.
    """
    trials: dict[TrialKey, pd.DataFrame] = {}
    for key, part in df.groupby(list(TRIAL_KEYS), sort=True):
        frames = part[frame].to_numpy()
        if not np.array_equal(frames, np.arange(frames[0], frames[0] + len(frames))):
            raise RecordingError(f"{path}: trial {key}: frame numbers are not consecutive")
        part = part.drop(columns=list(TRIAL_KEYS)).reset_index(drop=True)
        part.insert(0, "time_s", (frames - first) / RATE_HZ)
        trials[(str(key[0]), str(key[1]), int(key[2]))] = part
    return trials


def load_angles(folder: Path = DEFAULT_FOLDER) -> dict[TrialKey, pd.DataFrame]:
    """``angles.parquet`` per (subject, task, trial): ``time_s``, ``frame``, angles (deg)."""
    path = Path(folder) / "angles.parquet"
    return split_trials(read_fixed_point(path, TRIAL_KEYS, "frame"), "frame", 0, path)


def load_markers(folder: Path = DEFAULT_FOLDER) -> dict[TrialKey, pd.DataFrame]:
    """The ``MARKER_FILES`` per trial: ``time_s`` (Vicon frame 1 at 0 s), ``Frame``, mm."""
    trials: dict[TrialKey, pd.DataFrame] = {}
    for name, tasks in MARKER_FILES.items():
        path = Path(folder) / name
        part = split_trials(read_fixed_point(path, TRIAL_KEYS, "Frame"), "Frame", 1, path)
        wrong = sorted({task for _, task, _ in part} - set(tasks))
        if wrong:
            raise RecordingError(f"{path}: tasks {wrong}, expected only {list(tasks)}")
        trials |= part
    return trials


def load_static(folder: Path = DEFAULT_FOLDER) -> dict[str, pd.DataFrame]:
    """``static.parquet`` per subject: ``time_s`` (Vicon frame 1 at 0 s), ``Frame``, mm.

    Each subject's calibration trial with every marker of its export, the anatomical
    landmarks (``RGTH``, ``RLEP``, ``RMEP``, ``RSPR``, ``RSPU`` and the left side's) among
    them; a gap is NaN. The exports start at Vicon frame 1-292.
    """
    path = Path(folder) / "static.parquet"
    df = read_fixed_point(path, ("subject",), "Frame")
    trials: dict[str, pd.DataFrame] = {}
    for subject, part in df.groupby("subject", sort=True):
        frames = part["Frame"].to_numpy()
        if not np.array_equal(frames, np.arange(frames[0], frames[0] + len(frames))):
            raise RecordingError(f"{path}: subject {subject}: frame numbers are not consecutive")
        part = part.drop(columns=["subject"]).reset_index(drop=True)
        part.insert(0, "time_s", (frames - 1) / RATE_HZ)
        trials[str(subject)] = part
    return trials


def load_subjects(folder: Path = DEFAULT_FOLDER) -> pd.DataFrame:
    """``subjects.csv``: one row per subject, the source sheet's columns."""
    path = Path(folder) / "subjects.csv"
    if not path.is_file():
        raise RecordingError(f"{path}: missing (the shipped UE_ADLdatabase files)")
    table = pd.read_csv(path, keep_default_na=False)
    if "Participant" not in table.columns:
        raise RecordingError(f"{path}, line 1: no 'Participant' column")
    return table
