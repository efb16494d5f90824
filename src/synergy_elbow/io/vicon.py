"""Vicon Nexus trajectory exports (CSV): marker positions, not joint angles.

The layout (written against the UE_ADLdatabase's Nexus 2.10 exports, which
``resources/ue_adl/rebuild.py`` reads through :func:`parse_trajectories`):

* line 1 ``Trajectories``; line 2 the frame rate (Hz);
* line 3 the marker labels ``,,<subject>:<marker>,,,<subject>:<marker>,,,...``;
* line 4 ``Frame,Sub Frame,X,Y,Z,X,Y,Z,...``; line 5 the units (``mm``);
* then one row per frame, ``Frame, Sub Frame`` and X, Y, Z per marker; an empty cell is a
  gap (the marker not seen). Cells past the last marker and rows of commas only are ignored.

Every bad file raises :class:`RecordingError` naming it and the line.
"""

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from synergy_elbow.io.plain import check_rate, fail

UNITS_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
FIRST_ROW = 6
"""The line of the first frame (after the five header lines)."""


@dataclass(frozen=True)
class Trajectories:
    """A parsed export: the rate line's text, the labels as written (``subject:marker``),
    the units line's cells and (frames, 2 + 3 * markers) values as in the file, NaN gaps."""

    rate: str
    labels: list[str]
    units: list[str]
    values: np.ndarray


def parse_number(text: str) -> float:
    """One CSV cell as a number; an empty cell (a Vicon gap) is NaN."""
    return float(text) if text.strip() else float("nan")


def parse_trajectories(path: str | os.PathLike, text: str) -> Trajectories:
    """The export ``text`` of ``path`` (named in errors), checked line by line."""
    lines = text.splitlines()
    if len(lines) < FIRST_ROW or lines[0].split(",")[0] != "Trajectories":
        raise fail(path, "not a Vicon Nexus 'Trajectories' export", 1)
    labels = [c for c in lines[2].split(",")[2::3] if c]
    if not labels:
        raise fail(path, "no marker labels (expected ',,<subject>:<marker>,,,...')", 3)
    if lines[3].split(",")[:2] != ["Frame", "Sub Frame"]:
        raise fail(path, f"expected 'Frame,Sub Frame,X,Y,Z,...', got {lines[3][:40]!r}", 4)
    width = 2 + 3 * len(labels)
    rows = []
    for number, line in enumerate(lines[FIRST_ROW - 1 :], start=FIRST_ROW):
        if not line.strip(","):
            continue
        cells = line.split(",")[:width]
        if len(cells) != width:
            raise fail(path, f"{len(cells)} values, expected {width} (2 + 3 per marker)", number)
        try:
            rows.append([parse_number(v) for v in cells])
        except ValueError:
            bad = next(i for i, v in enumerate(cells) if not _is_number(v))
            what = f"{_column(labels, bad)}: {cells[bad]!r} is not a number"
            raise fail(path, what, number) from None
    if not rows:
        raise fail(path, "no frames after the five header lines")
    values = np.array(rows, dtype=np.float64)
    frames = values[:, 0]
    if not np.array_equal(frames, np.arange(frames[0], frames[0] + len(frames))):
        raise fail(path, "frame numbers are not consecutive")
    units = lines[4].split(",")[2:width]
    return Trajectories(lines[1].split(",")[0], labels, units, values)


def _is_number(text: str) -> bool:
    try:
        parse_number(text)
    except ValueError:
        return False
    return True


def _column(labels: list[str], index: int) -> str:
    if index < 2:
        return ("Frame", "Sub Frame")[index]
    return f"{labels[(index - 2) // 3]} {'XYZ'[(index - 2) % 3]}"


def marker_name(label: str) -> str:
    """``subject:marker`` -> ``marker`` (a label without a subject is the marker)."""
    return label.rsplit(":", 1)[-1]


def read_vicon_markers(path: str | os.PathLike) -> pd.DataFrame:
    """A Vicon Nexus trajectory CSV as ``time_s`` (Vicon frame 1 at 0 s, so an export that
    starts later keeps the capture's clock), ``frame`` and ``<marker>_X/_Y/_Z`` in metres,
    gaps NaN. ``attrs``: ``format`` ``vicon``, ``source_fs_hz`` and the ``subject``."""
    path = Path(path)
    if not path.is_file():
        raise fail(path, "file not found")
    parsed = parse_trajectories(path, path.read_bytes().decode("utf-8-sig", errors="replace"))
    try:
        rate = float(parsed.rate)
    except ValueError:
        raise fail(path, f"rate {parsed.rate!r} is not a number (Hz)", 2) from None
    check_rate(path, rate, "line 2", 2)
    scale = _scales(path, parsed)
    names = [marker_name(label) for label in parsed.labels]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise fail(path, f"marker(s) {twice} appear twice", 3)
    if np.any(parsed.values[:, 1] != 0):
        row = int(np.flatnonzero(parsed.values[:, 1] != 0)[0])
        raise fail(path, "a Sub Frame other than 0 (sub-frame rows are not supported)", row + 6)
    frames = parsed.values[:, 0]
    out = {"time_s": (frames - 1) / rate, "frame": frames.astype(np.int64)}
    for k, name in enumerate(names):
        for a, axis in enumerate("XYZ"):
            out[f"{name}_{axis}"] = parsed.values[:, 2 + 3 * k + a] * scale[3 * k + a]
    df = pd.DataFrame(out)
    subjects = sorted({label.rsplit(":", 1)[0] for label in parsed.labels if ":" in label})
    df.attrs |= {"format": "vicon", "source_fs_hz": rate, "subject": ",".join(subjects)}
    return df


def _scales(path: Path, parsed: Trajectories) -> np.ndarray:
    """Metres per unit for each X/Y/Z column, from the units line (line 5)."""
    units = parsed.units + [""] * (3 * len(parsed.labels) - len(parsed.units))
    scale = []
    for i, unit in enumerate(units):
        if unit.strip() not in UNITS_M:
            column = _column(parsed.labels, i + 2)
            raise fail(path, f"{column}: unit {unit!r}, expected one of {sorted(UNITS_M)}", 5)
        scale.append(UNITS_M[unit.strip()])
    return np.array(scale)
