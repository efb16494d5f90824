"""The movement goal as a predictor input (issue 26; docs/study3.md, "Goal models").

A goal model gets, besides the shoulder (and head) angles, where the current target is:
its position relative to the shoulder centre in the thorax frame, in centimetres, one
column per axis (:data:`GOAL_COLUMNS`), as a device could take it from gaze tracking and a
camera (Mick et al. 2021, Segas et al. 2023). The positions come from the recording's
sidecar: ``targets`` (thorax frame, m) and ``segments.shoulder`` (the shoulder centre in
the same frame, m; the origin when absent). Every sample of a movement carries its own
target's goal, the return to rest included (the target is the movement's goal until the
next one is shown).

A vision system's goal is not exact. :class:`VisionGoal` names the two errors the closed
loop and the evaluations apply: a position error (an offset of ``sd_cm`` per axis, drawn
once per reach) and a wrong goal (the nearest other target, in ``wrong_share`` of the
reaches).
"""

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

GOAL_COLUMNS = ("goal_x", "goal_y", "goal_z")
"""The goal's columns: the target relative to the shoulder centre, thorax frame, cm."""
GOAL_UNIT = "cm"


class GoalError(ValueError):
    """Goal positions that cannot be had; the message names the file."""


def is_goal(column: str) -> bool:
    """Whether ``column`` is one of the goal's columns."""
    return column in GOAL_COLUMNS


def goal_positions(meta: Mapping[str, Any], /, *, source: str) -> dict[int, FloatArray]:
    """``{target: goal (3,) cm}`` from a sidecar's ``targets`` and ``segments.shoulder``;
    raises :class:`GoalError` naming ``source`` when the sidecar has no usable targets."""
    raw = meta.get("targets")
    if not isinstance(raw, Mapping) or not raw:
        raise GoalError(
            f"{source}: no 'targets' (target positions, thorax frame, m: "
            '{"1": [x, y, z], ...}); the goal models need them (study3.goal_models)'
        )
    segments = meta.get("segments")
    shoulder = np.zeros(3)
    if isinstance(segments, Mapping) and "shoulder" in segments:
        shoulder = np.asarray(segments["shoulder"], dtype=float)
        if shoulder.shape != (3,) or not np.all(np.isfinite(shoulder)):
            raise GoalError(f"{source}: segments.shoulder must be [x, y, z] in m, got {shoulder}")
    out = {}
    for key, value in raw.items():
        point = np.asarray(value, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise GoalError(f"{source}: target {key!r} must be [x, y, z] in m, got {value!r}")
        out[int(key)] = (point - shoulder) * 100.0
    return out


def with_goal(
    movements: pd.DataFrame, goals: Mapping[int, FloatArray], /, *, source: str
) -> pd.DataFrame:
    """``movements`` with :data:`GOAL_COLUMNS` from each row's target; raises
    :class:`GoalError` naming ``source`` for a movement whose target is unknown or has no
    position there."""
    targets = movements["target"]
    missing = sorted({str(t) for t in targets.unique() if pd.isna(t) or int(t) not in goals})
    if missing:
        raise GoalError(
            f"{source}: no goal for target(s) {', '.join(missing)} "
            f"(positions given for {sorted(goals)})"
        )
    table = np.stack([goals[k] for k in sorted(goals)])
    index = {k: i for i, k in enumerate(sorted(goals))}
    rows = table[[index[int(t)] for t in targets.to_numpy()]]
    out = movements.copy()
    for i, column in enumerate(GOAL_COLUMNS):
        out[column] = rows[:, i] if len(rows) else np.empty(0)
    return out


def goal_frames(at: NDArray[np.int64], goals: FloatArray, n_frames: int, /) -> FloatArray:
    """The goal of every frame of a stream of ``n_frames``: the goal of the movement each of
    the frames ``at`` belongs to (``goals`` row by row), held until the next movement's and,
    before the first, that one's (the target is shown before the reach starts)."""
    frames = pd.DataFrame(np.full((n_frames, len(GOAL_COLUMNS)), np.nan))
    frames.iloc[np.asarray(at)] = np.asarray(goals, dtype=float)
    return frames.bfill().ffill().to_numpy(float)


@dataclass(frozen=True)
class VisionGoal:
    """The goal as a vision system gives it: an offset of ``sd_cm`` per axis (drawn once
    per reach) and, in ``wrong_share`` of the reaches, the nearest other target instead."""

    sd_cm: float = 0.0
    wrong_share: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.sd_cm) and self.sd_cm >= 0):
            raise ValueError(f"VisionGoal: sd_cm must be finite and >= 0, got {self.sd_cm}")
        if not 0 <= self.wrong_share <= 1:
            raise ValueError(f"VisionGoal: wrong_share must be in [0, 1], got {self.wrong_share}")

    def perceive(
        self, target: int, goals: Mapping[int, FloatArray], rng: np.random.Generator
    ) -> FloatArray:
        """The goal (cm) of one reach to ``target``; always three normal draws and one
        uniform from ``rng``, so that every error model uses the stream alike."""
        wrong = rng.random() < self.wrong_share
        offset = self.sd_cm * rng.standard_normal(len(GOAL_COLUMNS))
        chosen = neighbour(target, goals) if wrong else target
        return np.asarray(goals[chosen], dtype=float) + offset


def neighbour(target: int, goals: Mapping[int, FloatArray]) -> int:
    """The target nearest to ``target`` (lowest number on a tie); itself when alone."""
    others = [k for k in sorted(goals) if k != target]
    if not others:
        return target
    distance = [float(np.linalg.norm(goals[k] - goals[target])) for k in others]
    return others[int(np.argmin(distance))]
