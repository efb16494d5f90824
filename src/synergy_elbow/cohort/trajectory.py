"""Fingertip paths (minimum jerk or a skewed, sharper or flatter variant; curved), trunk lean
and head turns over time."""

from dataclasses import dataclass

import numpy as np

from synergy_elbow.cohort.schedule import Plan
from synergy_elbow.kinematics import FloatArray

_UP = np.array([0.0, 1.0, 0.0])


def minimum_jerk(tau: FloatArray) -> FloatArray:
    """Minimum-jerk position profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (Flash & Hogan)."""
    t = np.clip(tau, 0.0, 1.0)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t**2)


def minimum_snap(tau: FloatArray) -> FloatArray:
    """Minimum-snap position profile 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: the next
    smoothness order after minimum jerk (peak / mean speed 2.1875)."""
    t = np.clip(tau, 0.0, 1.0)
    return t**4 * (35.0 - 84.0 * t + 70.0 * t**2 - 20.0 * t**3)


SKEW_LIMIT = 0.9
"""|skew| below 1 keeps the time warp monotone; 0.9 leaves a margin."""
PEAKEDNESS_LIMITS = (-4.0 / 3.0, 1.0)
"""The blend's range where the speed stays single-peaked (below -4/3 it dips at mid-reach)
and the progress monotone (above 1 it runs backwards near the ends)."""


def stroke_progress(tau: FloatArray, skew: float = 0.0, peakedness: float = 0.0) -> FloatArray:
    """Progress s(tau) of one stroke, 0 to 1, zero velocity and acceleration at both ends.

    ``skew`` warps time, w = tau + skew tau (1 - tau), so the peak speed comes earlier
    (+) or later (-); ``peakedness`` blends in minimum snap, s = mj(w) + p (ms(w) - mj(w)),
    sharper (+) or flatter (-). Both 0: exactly :func:`minimum_jerk`.
    """
    if skew == 0.0 and peakedness == 0.0:
        return minimum_jerk(tau)
    t = np.clip(tau, 0.0, 1.0)
    w = t + float(np.clip(skew, -SKEW_LIMIT, SKEW_LIMIT)) * t * (1.0 - t)
    mj = minimum_jerk(w)
    return mj + float(np.clip(peakedness, *PEAKEDNESS_LIMITS)) * (minimum_snap(w) - mj)


def peak_speed_factor(skew: float, peakedness: float) -> float:
    """Peak of ds/dtau of :func:`stroke_progress` over minimum jerk's (1.875)."""
    tau = np.linspace(0.0, 1.0, 2001)
    speed = np.gradient(stroke_progress(tau, skew, peakedness), tau)
    return float(speed.max() / 1.875)


@dataclass(frozen=True)
class Excursion:
    """Per-movement spatial parameters, world frame (m) and degrees."""

    rest_before: FloatArray  # (M, 3) where each movement starts
    endpoint: FloatArray  # (M, 3) where the fingertip lands
    rest_after: FloatArray  # (M, 3) where it returns
    bend_out: FloatArray  # (M, 3) peak path deviation of the outward reach, m
    bend_back: FloatArray  # (M, 3) peak path deviation of the return, m
    lean_deg: FloatArray  # (M,) trunk lean at the target
    swivel_noise_deg: FloatArray  # (M,) swivel offset at the target
    shape: FloatArray | None = None  # (M, 2, 2) skew, peakedness of the reach, the return
    miss: FloatArray | None = None  # (M, 3) the reach's primary sub-movement's miss, m
    correction_share: float = 0.3  # the corrective sub-movement's share of the reach time


def path_bend(start: FloatArray, end: FloatArray, lateral: float, vertical: float) -> FloatArray:
    """Peak deviation vector of a curved path: fractions of the distance, sideways and up."""
    delta = end - start
    dist = float(np.linalg.norm(delta))
    if dist < 1e-9:
        return np.zeros(3)
    axis = delta / dist
    side = np.cross(axis, _UP)
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-6 else np.array([0, 0, 1.0])
    up = _UP - (_UP @ axis) * axis
    up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else np.cross(side, axis)
    return dist * (lateral * side + vertical * up)


def _stroke(
    time_s: FloatArray,
    t0: float,
    t1: float,
    a: FloatArray,
    b: FloatArray,
    bend: FloatArray,
    shape: FloatArray | None = None,
    miss: FloatArray | None = None,
    share: float = 0.3,
) -> tuple[FloatArray, FloatArray]:
    """Positions (n, 3) and progress s (n,) of one curved stroke a -> b; ``shape`` (skew,
    peakedness) of its speed profile, None: minimum jerk. With ``miss`` (3,) the primary
    stroke aims at b + miss and a minimum-jerk correction of -miss over the last ``share``
    of the time brings the hand onto b (Meyer et al. 1988's corrective sub-movement)."""
    tau = (time_s - t0) / (t1 - t0)
    s = minimum_jerk(tau) if shape is None else stroke_progress(tau, *shape)
    if miss is None:
        pos = a + s[:, None] * (b - a) + np.sin(np.pi * s)[:, None] * bend
        return pos, s
    m = minimum_jerk((tau - (1.0 - share)) / share)
    pos = a + s[:, None] * (b + miss - a) + np.sin(np.pi * s)[:, None] * bend - m[:, None] * miss
    return pos, s


def hand_timeline(time_s: FloatArray, plan: Plan, exc: Excursion) -> tuple[FloatArray, FloatArray]:
    """World fingertip positions (N, 3) and reach weight w (N,): 0 at rest, 1 at target."""
    pos = np.repeat(exc.rest_before[:1], len(time_s), axis=0)
    weight = np.zeros(len(time_s))
    for i in range(len(plan.target)):
        sl = _slice(time_s, plan.onset_s[i], plan.reach_end_s[i])
        pos[sl], weight[sl] = _stroke(
            time_s[sl],
            plan.onset_s[i],
            plan.reach_end_s[i],
            exc.rest_before[i],
            exc.endpoint[i],
            exc.bend_out[i],
            None if exc.shape is None else exc.shape[i, 0],
            None if exc.miss is None else exc.miss[i],
            exc.correction_share,
        )
        sl = _slice(time_s, plan.reach_end_s[i], plan.return_start_s[i])
        pos[sl], weight[sl] = exc.endpoint[i], 1.0
        sl = _slice(time_s, plan.return_start_s[i], plan.offset_s[i])
        back, s = _stroke(
            time_s[sl],
            plan.return_start_s[i],
            plan.offset_s[i],
            exc.endpoint[i],
            exc.rest_after[i],
            exc.bend_back[i],
            None if exc.shape is None else exc.shape[i, 1],
        )
        pos[sl], weight[sl] = back, 1.0 - s
        nxt = plan.onset_s[i + 1] if i + 1 < len(plan.target) else np.inf
        pos[_slice(time_s, plan.offset_s[i], nxt)] = exc.rest_after[i]
    return pos, weight


def _slice(time_s: FloatArray, t0: float, t1: float) -> slice:
    """Samples with t0 <= t < t1 (time_s sorted)."""
    return slice(int(np.searchsorted(time_s, t0)), int(np.searchsorted(time_s, t1)))


def movement_index(time_s: FloatArray, plan: Plan) -> FloatArray:
    """Index of the movement each sample belongs to (last onset before it; 0 before any)."""
    return np.clip(np.searchsorted(plan.onset_s, time_s, side="right") - 1, 0, None)


def transitions(
    time_s: FloatArray, start: FloatArray, changes: list[tuple[float, float, FloatArray]]
) -> FloatArray:
    """Piecewise minimum-jerk moves between postures.

    ``changes`` holds ``(t_start_s, duration_s, new_value)``, applied in time order; a move
    starts from wherever the previous one had got to, so overlapping moves stay smooth in
    position.
    """
    out = np.repeat(np.asarray(start, float)[None, :], len(time_s), axis=0)
    for t0, dur, value in sorted(changes, key=lambda c: c[0]):
        i0 = int(np.searchsorted(time_s, t0))
        if i0 >= len(time_s):
            continue
        v0 = out[i0].copy()
        s = minimum_jerk((time_s[i0:] - t0) / dur)
        out[i0:] = v0 + s[:, None] * (np.asarray(value, float) - v0)
    return out
