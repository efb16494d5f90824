"""Axis Neuron's joint-angle CSV export: the BVH motion channels as named columns.

The assumed format (``docs/importing.md`` says why and how to adapt it): one header line,
then one row per frame, comma- (or tab-) separated;

* a time column, seconds: ``Time``, ``time``, ``time_s``, ``Time(Second)`` or ``Time (s)``;
* per joint three rotation columns ``<Joint>-<A>rotation`` or ``<Joint>-<A>`` with ``A`` in
  X, Y, Z (an optional ``<quantity>:`` prefix is ignored): the joint's *local* rotation in
  degrees, exactly the BVH channel values, the Euler order being the order of the columns
  (Axis Neuron: Y, X, Z);
* optional ``<Joint>-<A>position`` columns (ignored: angles need rotations only).

A CSV carries no hierarchy, so joints are chained through the Perception Neuron skeleton
(:data:`~synergy_elbow.io.skeleton.PN_PARENTS`) or a ``parents`` mapping given as option.
"""

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from synergy_elbow.io.plain import (
    MAX_ROTATION_DEG,
    _parse_numeric,
    _split_checked,
    check_columns_bound,
    check_header,
    check_rate,
    fail,
)
from synergy_elbow.io.skeleton import PN_PARENTS

TIME_NAMES = ("time_s", "time", "time(second)", "time (s)", "time(s)")
_CHANNEL = re.compile(
    r"^(?:(?P<prefix>[^:]*):\s*)?(?P<joint>[A-Za-z][A-Za-z0-9_]*)[-.](?P<axis>[XYZxyz])"
    r"(?:\s*(?P<kind>rotation|position))?$",
    flags=re.IGNORECASE,
)


_NOT_ANGLES = ("velocit", "acceler", "quaternion", "gyro")


def channel_of(column: str) -> tuple[str, str, str] | None:
    """``(joint, axis, 'rotation'|'position')`` of an Axis Neuron column name, else None."""
    m = _CHANNEL.match(column.strip())
    if m is None:
        return None
    prefix = (m["prefix"] or "").lower()
    if any(word in prefix for word in _NOT_ANGLES):
        return None  # velocities, accelerations, quaternions: not joint angles
    position = "displacement" in prefix or "position" in prefix
    kind = "position" if position else (m["kind"] or "rotation").lower()
    return m["joint"], m["axis"].upper(), kind


def looks_like_axis_csv(header: list[str]) -> bool:
    """Whether a CSV header names joint channels (rather than SPEC §2 angle columns)."""
    return any(channel_of(c) is not None for c in header)


@dataclass(frozen=True)
class AxisCsv:
    """A parsed joint-angle CSV: frame times and per-joint local Euler angles."""

    path: str
    time_s: np.ndarray
    euler: dict[str, tuple[str, np.ndarray]]
    parents: dict[str, str | None]

    @property
    def n_frames(self) -> int:
        return len(self.time_s)

    def parent_of(self, name: str) -> str | None:
        return self.parents.get(name)

    def has_joint(self, name: str) -> bool:
        return name in self.euler

    def local_rotation(self, name: str) -> Rotation:
        order, values = self.euler[name]
        return Rotation.from_euler(order, np.nan_to_num(values), degrees=True)

    def missing_rows(self, names: list[str]) -> np.ndarray:
        """Rows where any rotation value of the given joints is missing (NaN)."""
        bad = np.zeros(self.n_frames, dtype=bool)
        for n in names:
            bad |= np.isnan(self.euler[n][1]).any(axis=1)
        return bad


def _delimited(text: str) -> str:
    first = text.lstrip("\ufeff").split("\n", 1)[0]
    if "," not in first and "\t" in first:
        return text.replace("\t", ",")
    return text.lstrip("\ufeff")


def _rotations(path: Path, columns: list[str], parents: dict[str, str | None]) -> dict:
    found: dict[str, dict[str, str]] = {}
    for col in columns:
        ch = channel_of(col)
        if ch is None:
            raise fail(
                path,
                f"column {col!r} is neither the time nor a '<Joint>-<X|Y|Z>rotation' channel",
                1,
            )
        joint, axis, kind = ch
        if joint not in parents:
            raise fail(
                path,
                f"column {col!r}: unknown joint {joint!r} (not in the skeleton; "
                "give its parent in the 'parents' option)",
                1,
            )
        if kind == "rotation":
            if axis in found.setdefault(joint, {}):
                raise fail(path, f"column {col!r}: joint {joint!r} has two {axis} rotations", 1)
            found[joint][axis] = col
    for joint, axes in found.items():
        if len(axes) != 3:
            raise fail(
                path,
                f"joint {joint!r} has rotation columns for {sorted(axes)}, expected X, Y and Z",
                1,
            )
    return found


def read_axis_csv(
    path: str | os.PathLike, *, parents: dict[str, str | None] | None = None
) -> AxisCsv:
    """Parse an Axis Neuron joint-angle CSV, checking every line."""
    path = Path(path)
    if not path.exists():
        raise fail(path, "file not found")
    parents = dict(PN_PARENTS if parents is None else parents)
    lines = _split_checked(path, _delimited(path.read_text(errors="replace")))
    df = _parse_numeric(path, lines)
    times = [c for c in df.columns if c.strip().lower() in TIME_NAMES]
    if len(times) != 1:
        raise fail(path, f"expected one time column (one of {TIME_NAMES}), found {times}", 1)
    rotations = _rotations(path, [c for c in df.columns if c != times[0]], parents)
    if not rotations:
        raise fail(path, "no joint rotation columns", 1)
    columns = [c for axes in rotations.values() for c in axes.values()]
    check_columns_bound(
        path, df, columns, limit_deg=MAX_ROTATION_DEG, why="not a rotation in degrees"
    )
    time_s = df[times[0]].to_numpy(dtype=float)
    _check_time(path, time_s)
    euler = {
        joint: ("".join(axes), df[list(axes.values())].to_numpy(dtype=float))
        for joint, axes in rotations.items()
    }
    return AxisCsv(str(path), time_s - time_s[0], euler, parents)


def _check_time(path: Path, time_s: np.ndarray) -> None:
    if np.isnan(time_s).any():
        raise fail(path, "time is missing", int(np.flatnonzero(np.isnan(time_s))[0]) + 2)
    steps = np.diff(time_s)
    if len(steps) == 0:
        raise fail(path, "a single frame: nothing to resample")
    if (steps <= 0).any():
        raise fail(path, "time is not strictly increasing", int(np.flatnonzero(steps <= 0)[0]) + 3)
    median = float(np.median(steps))
    check_rate(path, 1.0 / median, f"the median time step {median:g} s", None)
    irregular = np.abs(steps / median - 1.0) > 0.05
    if irregular.any():
        row = int(np.flatnonzero(irregular)[0])
        raise fail(
            path,
            f"irregular frame time {steps[row]:.6f} s (median {median:.6f} s): frames missing?",
            row + 3,
        )


def frame_rate_hz(table: AxisCsv) -> float:
    """The CSV's frame rate from its median time step."""
    return 1.0 / float(np.median(np.diff(table.time_s)))


def header_columns(path: str | os.PathLike) -> list[str]:
    """The header's column names (cheap)."""
    with open(path, encoding="utf-8-sig", errors="replace") as fh:
        first = fh.readline().strip()
    sep = "," if "," in first or "\t" not in first else "\t"
    names = first.split(sep) if first else []
    check_header(path, names)
    return [c.strip() for c in names]
