"""The plain documented recording CSV, its cue-event and metadata sidecars.

A recording ``<name>.csv`` has a header line and one row per frame: ``time_s`` then the
SPEC §2 angle columns in degrees that the recording provides. Beside it, optionally:

* ``<name>.events.csv``: one row per cued movement, ``cue_on_s, cue_off_s, target,
  repetition`` (``cue_off_s`` empty for self-paced cues);
* ``<name>.json``: metadata (``fs_hz``, ``amputee``, ``segments``, ``targets``...).

The synthetic cohort writes exactly this format, so its recordings enter the pipeline by the
same reader as a user's own.
"""

import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from synergy_elbow.angles import ANGLE_COLUMNS
from synergy_elbow.tables import atomic_path, write_text

EVENT_COLUMNS = ("cue_on_s", "cue_off_s", "target", "repetition")


class RecordingError(ValueError):
    """A recording file cannot be read; the message names the file and, if any, the line."""


def fail(path: os.PathLike | str, what: str, line: int | None = None) -> RecordingError:
    """The error for ``path`` (and ``line``, 1-based, when there is one)."""
    where = f"{path}, line {line}" if line is not None else f"{path}"
    return RecordingError(f"{where}: {what}")


def sidecar_paths(path: str | os.PathLike) -> dict[str, Path]:
    """Paths of a recording's events and metadata sidecars."""
    p = Path(path)
    stem = p.with_suffix("")
    return {"events": Path(f"{stem}.events.csv"), "meta": Path(f"{stem}.json")}


def _split_checked(path: Path, text: str) -> list[str]:
    lines = text.replace("\r\n", "\n").split("\n")
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines or not lines[0].strip():
        raise fail(path, "empty file: expected a header line starting with time_s")
    n_fields = lines[0].count(",") + 1
    for number, line in enumerate(lines[1:], start=2):
        if line.count(",") + 1 != n_fields:
            raise fail(
                path, f"{line.count(',') + 1} fields, expected {n_fields} as in the header", number
            )
    if len(lines) < 2:
        raise fail(path, "no data rows after the header")
    return lines


def _parse_numeric(path: Path, lines: list[str]) -> pd.DataFrame:
    raw = pd.read_csv(io.StringIO("\n".join(lines)), dtype=str, keep_default_na=False)
    raw.columns = [c.strip() for c in raw.columns]
    out = {}
    for col in raw.columns:
        text = raw[col].str.strip()
        values = pd.to_numeric(text.replace({"": "nan", "NaN": "nan"}), errors="coerce")
        bad = values.isna() & ~text.str.lower().isin(["", "nan"])
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise fail(path, f"column {col!r}: {text.iloc[row]!r} is not a number", row + 2)
        out[col] = values.astype(float)
    return pd.DataFrame(out)


def read_plain_csv(path: str | os.PathLike) -> pd.DataFrame:
    """Read a plain recording CSV (``time_s`` + angle columns), checking every line."""
    path = Path(path)
    if not path.exists():
        raise fail(path, "file not found")
    lines = _split_checked(path, path.read_text(errors="replace"))
    df = _parse_numeric(path, lines)
    if "time_s" not in df.columns:
        raise fail(path, f"no time_s column in the header (found {list(df.columns)})", 1)
    unknown = [c for c in df.columns if c != "time_s" and c not in ANGLE_COLUMNS]
    if unknown:
        raise fail(path, f"unknown columns {unknown}; expected time_s and {ANGLE_COLUMNS}", 1)
    if len(set(df.columns)) != len(df.columns):
        raise fail(path, "duplicated column names in the header", 1)
    if df["time_s"].isna().any():
        row = int(np.flatnonzero(df["time_s"].isna().to_numpy())[0])
        raise fail(path, "time_s is missing", row + 2)
    return df


def read_events(path: str | os.PathLike) -> pd.DataFrame | None:
    """Read a cue-event sidecar; ``None`` when the file does not exist."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        raise fail(path, f"unreadable events file: {err}") from err
    missing = [c for c in EVENT_COLUMNS if c not in df.columns]
    if missing:
        raise fail(path, f"missing event columns {missing}; expected {EVENT_COLUMNS}", 1)
    for col in ("cue_on_s", "target", "repetition"):
        if df[col].isna().any() or not pd.api.types.is_numeric_dtype(df[col]):
            raise fail(path, f"column {col!r} must be numeric and complete")
    return df.astype({"cue_on_s": float, "cue_off_s": float, "target": int, "repetition": int})


def read_meta(path: str | os.PathLike) -> dict[str, Any]:
    """Read a metadata sidecar; an empty dict when the file does not exist."""
    path = Path(path)
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise fail(path, f"invalid JSON: {err.msg}", err.lineno) from err


def check_sidecar_rate(
    meta: dict[str, Any], *, meta_path: str | os.PathLike, source: str, data_rate_hz: float
) -> None:
    """A sidecar's ``fs_hz`` must agree with the rate of the recording's own time stamps
    (within 0.5 %): otherwise one of them is wrong, and which is unknown."""
    stated = meta.get("fs_hz")
    if stated is None:
        return
    try:
        stated = float(stated)
    except (TypeError, ValueError):
        raise fail(meta_path, f"fs_hz {stated!r} is not a number") from None
    if not abs(stated - data_rate_hz) <= 0.005 * data_rate_hz:
        raise fail(
            meta_path,
            f"fs_hz is {stated:g} Hz, but the time stamps of {source} are at "
            f"{data_rate_hz:g} Hz; correct the sidecar or the recording",
        )


def check_plain_rate(path: str | os.PathLike, samples: pd.DataFrame, fs_hz: float) -> None:
    """The plain CSV is documented at the pipeline rate: check ``time_s`` against ``fs_hz``."""
    dt = np.diff(samples["time_s"].to_numpy())
    if len(dt) and (dt <= 0).any():
        row = int(np.flatnonzero(dt <= 0)[0])
        raise fail(path, "time_s is not strictly increasing", row + 3)
    if len(dt) and abs(np.median(dt) * fs_hz - 1.0) > 0.01:
        raise fail(path, f"sampled at {1 / np.median(dt):.2f} Hz, expected {fs_hz:g} Hz")


def write_recording(
    path: str | os.PathLike,
    samples: pd.DataFrame,
    *,
    events: pd.DataFrame | None = None,
    meta: Mapping[str, Any] | None = None,
) -> None:
    """Write a recording and its sidecars, each atomically."""
    tmp, target = atomic_path(path)
    try:
        samples.to_csv(tmp, index=False, float_format="%.6f")
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
    side = sidecar_paths(path)
    if events is not None:
        write_text(events.loc[:, list(EVENT_COLUMNS)].to_csv(index=False), side["events"])
    if meta is not None:
        write_text(json.dumps(meta, indent=2, sort_keys=True), side["meta"])
