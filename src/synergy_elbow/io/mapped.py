"""A joint-angle CSV of another lab's layout, read through a declared column map.

The map (config ``data.importer.column_map``) names, for each SPEC §2 column the file
provides, its source column and an optional sign and offset:
``{"el_y": {"column": "elbow flexion-extension", "sign": 1, "offset_deg": 0}}``, or the
compact ``{"el_y": "elbow flexion-extension"}`` (sign 1, offset 0). A value is
``sign * source + offset_deg`` after the source is converted to degrees (``angle_unit``).
A map is a declaration of the file's conventions, which the reader cannot check: whether
a source angle *is* a SPEC §2 angle is the user's claim. ``docs/importing.md`` documents it.
"""

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from synergy_elbow.angles import ANGLE_COLUMNS
from synergy_elbow.io.plain import (
    MAX_ANGLE_DEG,
    _parse_numeric,
    _split_checked,
    check_columns_bound,
    check_header,
    check_rate,
    fail,
)

ANGLE_UNITS = {"deg": 1.0, "rad": 180.0 / np.pi}
_KEYS = {"column", "sign", "offset_deg"}
RATE_TOLERANCE = 0.01
"""Largest relative deviation of one time step from the median (a uniform clock)."""


@dataclass(frozen=True)
class Mapped:
    """One SPEC §2 column's source: ``sign * source (deg) + offset_deg``."""

    column: str
    sign: float = 1.0
    offset_deg: float = 0.0


def parse_column_map(path: os.PathLike | str, column_map: Mapping[str, Any]) -> dict[str, Mapped]:
    """The checked map (SPEC §2 column -> :class:`Mapped`); a bad entry fails naming the
    key of ``data.importer.column_map``."""
    where = "data.importer.column_map"
    if not isinstance(column_map, Mapping) or not column_map:
        raise fail(path, f"{where} must map SPEC §2 columns to source columns, got {column_map!r}")
    out = {}
    for key, spec in column_map.items():
        if key not in ANGLE_COLUMNS:
            raise fail(path, f"{where}: {key!r} is not a SPEC §2 column; allowed {ANGLE_COLUMNS}")
        out[key] = _entry(path, f"{where}.{key}", spec)
    sources = [m.column for m in out.values()]
    twice = sorted({c for c in sources if sources.count(c) > 1})
    if twice:
        raise fail(path, f"{where}: source column(s) {twice} mapped to more than one column")
    return out


def _entry(path: os.PathLike | str, where: str, spec: Any) -> Mapped:
    if isinstance(spec, str):
        spec = {"column": spec}
    if not isinstance(spec, Mapping):
        raise fail(path, f"{where}: expected a column name or {{column, sign, offset_deg}}")
    unknown = sorted(set(spec) - _KEYS)
    if unknown or "column" not in spec:
        raise fail(path, f"{where}: keys {sorted(spec)}; allowed {sorted(_KEYS)}, column required")
    column, sign, offset = spec["column"], spec.get("sign", 1), spec.get("offset_deg", 0)
    if not isinstance(column, str) or not column.strip():
        raise fail(path, f"{where}.column: expected a source column name, got {column!r}")
    if isinstance(sign, bool) or sign not in (1, -1):
        raise fail(path, f"{where}.sign: expected 1 or -1, got {sign!r}")
    if isinstance(offset, bool) or not isinstance(offset, int | float) or not np.isfinite(offset):
        raise fail(path, f"{where}.offset_deg: expected a finite number (deg), got {offset!r}")
    return Mapped(column.strip(), float(sign), float(offset))


def unit_factor(path: os.PathLike | str, angle_unit: str) -> float:
    """Degrees per unit of the file's angles; an unknown unit fails naming the config key."""
    if angle_unit not in ANGLE_UNITS:
        raise fail(
            path, f"data.importer.angle_unit {angle_unit!r} unknown; allowed {sorted(ANGLE_UNITS)}"
        )
    return ANGLE_UNITS[angle_unit]


def header_of(path: Path) -> list[str]:
    """The header's column names, spaces stripped (duplicates fail, naming both fields)."""
    if not path.exists():
        raise fail(path, "file not found")
    with open(path, encoding="utf-8-sig", errors="replace") as fh:
        first = fh.readline().rstrip("\r\n")
    if not first.strip():
        raise fail(path, "empty file: expected a header line of column names", 1)
    names = first.split(",")
    check_header(path, names)
    return [n.strip() for n in names]


def check_mapped_header(
    path: Path, header: list[str], columns: dict[str, Mapped], time_column: str | None
) -> None:
    """Every mapped source column (and the time column) must be in the header."""
    wanted = [(f"data.importer.column_map.{k}", m.column) for k, m in columns.items()]
    wanted += [("data.importer.time_column", time_column)] if time_column else []
    for key, name in wanted:
        if name not in header:
            shown = ", ".join(header[:12]) + (" ..." if len(header) > 12 else "")
            raise fail(path, f"no column {name!r} ({key}) in the header; it has {shown}", 1)


def source_rate(
    path: Path, table: pd.DataFrame, time_column: str | None, source_fs_hz: float | None
) -> tuple[float, float]:
    """The file's frame rate (Hz) and its first time (s): the time column's, checked uniform
    and increasing, or ``source_fs_hz`` from 0 s. Exactly one of the two must be given."""
    if (time_column is None) == (source_fs_hz is None):
        raise fail(
            path,
            "a mapped CSV needs exactly one of data.importer.time_column (a column of seconds) "
            "and data.importer.source_fs_hz (the rate of a file without one)",
        )
    if time_column is None:
        check_rate(path, float(source_fs_hz), "data.importer.source_fs_hz", None)
        return float(source_fs_hz), 0.0
    t = table[time_column].to_numpy(dtype=float)
    if not np.isfinite(t).all():
        raise fail(
            path, f"column {time_column!r}: a time is missing", int(np.argmin(np.isfinite(t))) + 2
        )
    dt = np.diff(t)
    if len(dt) == 0 or (dt <= 0).any():
        row = int(np.flatnonzero(dt <= 0)[0]) + 3 if len(dt) else 2
        raise fail(path, f"column {time_column!r}: times not strictly increasing", row)
    step = float(np.median(dt))
    off = np.flatnonzero(np.abs(dt / step - 1.0) > RATE_TOLERANCE)
    if len(off):
        raise fail(
            path,
            f"column {time_column!r}: a step of {dt[off[0]]:g} s, not {step:g} s",
            int(off[0]) + 3,
        )
    check_rate(path, 1.0 / step, f"column {time_column!r}", None)
    return 1.0 / step, float(t[0])


def read_mapped_csv(
    path: str | os.PathLike,
    *,
    column_map: Mapping[str, Any],
    angle_unit: str = "deg",
    time_column: str | None = None,
    source_fs_hz: float | None = None,
) -> tuple[pd.DataFrame, float, float]:
    """The mapped SPEC §2 columns in degrees at the file's rate, that rate (Hz) and the
    first frame's time (s). Every line is checked; a bad cell fails naming line and column."""
    path = Path(path)
    columns = parse_column_map(path, column_map)
    factor = unit_factor(path, angle_unit)
    check_mapped_header(path, header_of(path), columns, time_column)
    lines = _split_checked(path, path.read_text(encoding="utf-8-sig", errors="replace"))
    used = [m.column for m in columns.values()] + ([time_column] if time_column else [])
    table = _parse_numeric(path, lines, only=used)
    fs_in, t0 = source_rate(path, table, time_column, source_fs_hz)
    return _mapped_angles(path, table, columns, factor, angle_unit), fs_in, t0


def _mapped_angles(
    path: os.PathLike | str,
    table: pd.DataFrame,
    columns: dict[str, Mapped],
    factor: float,
    angle_unit: str,
) -> pd.DataFrame:
    degrees = table[[m.column for m in columns.values()]] * factor
    why = f"read as {angle_unit}: check data.importer.angle_unit"
    check_columns_bound(path, degrees, list(degrees.columns), limit_deg=MAX_ANGLE_DEG, why=why)
    order = [c for c in ANGLE_COLUMNS if c in columns]
    angles = {
        k: columns[k].sign * degrees[columns[k].column] + columns[k].offset_deg for k in order
    }
    return pd.DataFrame(angles)


def map_table(
    source: os.PathLike | str,
    table: pd.DataFrame,
    /,
    *,
    column_map: Mapping[str, Any],
    angle_unit: str = "deg",
) -> pd.DataFrame:
    """A table already read (one row per frame, the source's column names) mapped as
    :func:`read_mapped_csv` maps a file: the SPEC §2 columns in degrees. ``source`` names
    it in errors (a missing column, a bad map entry, an angle out of bounds)."""
    columns = parse_column_map(source, column_map)
    factor = unit_factor(source, angle_unit)
    missing = [(k, m.column) for k, m in columns.items() if m.column not in table.columns]
    if missing:
        key, name = missing[0]
        raise fail(source, f"no column {name!r} (data.importer.column_map.{key})")
    return _mapped_angles(source, table.reset_index(drop=True), columns, factor, angle_unit)


def mapped_columns(
    path: str | os.PathLike, *, column_map: Mapping[str, Any], time_column: str | None = None
) -> list[str]:
    """The SPEC §2 columns a mapped file provides, from its header (a missing source fails)."""
    path = Path(path)
    columns = parse_column_map(path, column_map)
    check_mapped_header(path, header_of(path), columns, time_column)
    return [c for c in ANGLE_COLUMNS if c in columns]
