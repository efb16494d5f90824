"""Embedded synthetic cohort: human-like reaching recordings for the three protocols.

A kinematic model of a 7-DOF right arm (``synergy_elbow.kinematics`` conventions) with
per-subject anthropometry and posture style, minimum-jerk hand paths and an IMU sensor
model. See ``docs/cohort.md`` for every assumption and its source.
"""

from synergy_elbow.cohort.params import SESSIONS, CohortConfig, subject_ids

__all__ = ["SESSIONS", "CohortConfig", "Recording", "generate_recording", "subject_ids"]


def __getattr__(name: str):
    # the generator (pandas, scipy) loads on first use: every job reads the cohort's
    # parameters through the config, few generate a recording (issue 15, job start)
    if name in ("Recording", "generate_recording"):
        from synergy_elbow.cohort import recording

        return getattr(recording, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
