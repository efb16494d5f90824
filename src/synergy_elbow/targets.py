"""Targets of movements segmented without cue timing, from the fingertip's reach end.

A continuous recording without an events sidecar is cut into movements by onset detection
(``preprocess.segment_recording`` with ``events=None``); each movement's target is then the
one nearest to the fingertip at the *reach end*: the sample where the fingertip is farthest
from where the movement started (centre-out-centre and table reaches alike turn round at
the target). The fingertip comes from ``kinematics.fingertip`` with a straight wrist, in the
thorax frame, so the target positions must be given in that frame (metres), as the cohort
writes them: metadata ``targets`` ``{"1": [x, y, z], ...}`` and ``segments``
``{"upper_arm_m", "forearm_m", "hand_m", "shoulder"}``.
"""

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from synergy_elbow.angles import ARM_ANGLES
from synergy_elbow.kinematics import ArmSegments, FloatArray, fingertip


class TargetError(ValueError):
    """Targets cannot be assigned (missing positions, segments or angles)."""


def segments_of(meta: Mapping[str, Any]) -> ArmSegments:
    """Arm segments from a metadata ``segments`` entry."""
    seg = meta.get("segments")
    need = ("upper_arm_m", "forearm_m", "hand_m")
    if not isinstance(seg, Mapping) or any(k not in seg for k in need):
        raise TargetError(f"metadata 'segments' must give {need} (and 'shoulder'), got {seg!r}")
    shoulder = tuple(float(v) for v in seg.get("shoulder", (0.0, 0.0, 0.0)))
    return ArmSegments(*(float(seg[k]) for k in need), shoulder=shoulder)  # type: ignore[arg-type]


def target_positions(meta: Mapping[str, Any]) -> dict[int, FloatArray]:
    """``{target number: position (3,)}`` from metadata ``targets``."""
    raw = meta.get("targets")
    if not isinstance(raw, Mapping) or not raw:
        raise TargetError("metadata has no 'targets' {\"1\": [x, y, z], ...}")
    out = {}
    for key, value in raw.items():
        point = np.asarray(value, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise TargetError(f"target {key!r}: expected [x, y, z] in metres, got {value!r}")
        out[int(key)] = point
    return out


def reach_end(tip: FloatArray) -> int:
    """Index of the sample farthest from the first one (the turning point of the reach)."""
    return int(np.argmax(np.linalg.norm(tip - tip[0], axis=1)))


def assign_targets(
    movements: pd.DataFrame,
    meta: Mapping[str, Any],
    /,
    *,
    max_distance_m: float | None = None,
) -> pd.DataFrame:
    """Fill ``target`` (nearest target to the fingertip's reach end) and ``repetition``
    (1, 2, ... per target in order of onset) of a movements table.

    A reach end farther than ``max_distance_m`` from every target gets target NA. Needs the
    five arm angles; raises :class:`TargetError` otherwise.
    """
    missing = [c for c in ARM_ANGLES if c not in movements.columns]
    if missing:
        raise TargetError(f"assign_targets: needs the arm angles, missing {missing}")
    segments, targets = segments_of(meta), target_positions(meta)
    numbers = np.array(sorted(targets))
    points = np.stack([targets[k] for k in numbers])
    out = movements.copy()
    chosen: dict[int, object] = {}
    for movement, rows in movements.groupby("movement", sort=True):
        rows = rows.sort_values("sample")
        tip = fingertip({c: rows[c].to_numpy(float) for c in ARM_ANGLES}, segments)
        distance = np.linalg.norm(points - tip[reach_end(tip)], axis=1)
        best = int(np.argmin(distance))
        far = max_distance_m is not None and distance[best] > max_distance_m
        chosen[int(movement)] = pd.NA if far else int(numbers[best])
    target = out["movement"].map(chosen)
    out["target"] = pd.array(target, dtype="Int64")
    order = pd.Series(chosen).dropna()
    repetition = order.groupby(order).cumcount() + 1
    out["repetition"] = pd.array(out["movement"].map(repetition.to_dict()), dtype="Int64")
    return out
