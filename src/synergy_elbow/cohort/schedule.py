"""Cue schedules and per-movement timing of the three protocols.

A plan holds, per cued movement, the cue times, the target and the boundaries of the
movement (onset = leaving rest, reach end, return start, offset = back at rest), all in
seconds on the continuous session clock.
"""

from dataclasses import dataclass

import numpy as np

from synergy_elbow.cohort.params import CohortConfig
from synergy_elbow.cohort.traits import SubjectTraits
from synergy_elbow.kinematics import FloatArray

IntArray = np.ndarray


@dataclass(frozen=True)
class Plan:
    """Timing of every movement of a session (arrays of one entry per movement)."""

    target: IntArray
    repetition: IntArray
    cue_on_s: FloatArray
    cue_off_s: FloatArray
    onset_s: FloatArray
    reach_end_s: FloatArray
    return_start_s: FloatArray
    offset_s: FloatArray
    end_s: float


def target_order(
    cfg: CohortConfig, protocol: str, session: str, rng: np.random.Generator
) -> IntArray:
    """Target sequence: shuffled blocks of all 8, or random targets for P1 ``d2``."""
    if protocol == "P1" and session == "d2":
        return rng.integers(1, 9, size=cfg.p1_d2_movements)
    blocks = {"P1": cfg.p1_d1_repetitions, "P2": cfg.p2_repetitions, "P3": cfg.p3_repetitions}[
        protocol
    ]
    return np.concatenate([rng.permutation(8) + 1 for _ in range(blocks)])


def movement_count(cfg: CohortConfig, protocol: str, session: str) -> int:
    """Number of cued movements of a session (the length of :func:`target_order`)."""
    if protocol == "P1" and session == "d2":
        return cfg.p1_d2_movements
    blocks = {"P1": cfg.p1_d1_repetitions, "P2": cfg.p2_repetitions, "P3": cfg.p3_repetitions}
    return 8 * blocks[protocol]


def repetitions(target: IntArray) -> IntArray:
    """1-based running count of each target within the session."""
    seen: dict[int, int] = {}
    out = np.empty(len(target), dtype=int)
    for i, t in enumerate(target):
        seen[int(t)] = seen.get(int(t), 0) + 1
        out[i] = seen[int(t)]
    return out


def reach_duration(
    distance_m: float, cfg: CohortConfig, traits: SubjectTraits, rng: np.random.Generator
) -> float:
    """Fitts-like duration (s) of one point-to-point reach with trial variability."""
    index_bits = np.log2(max(2.0 * distance_m / cfg.target_width_m, 1.0))
    mean = (cfg.fitts_a_s + cfg.fitts_b_s_per_bit * index_bits) * traits.speed_factor
    return float(max(0.25, mean * (1.0 + cfg.duration_cv * rng.standard_normal())))


def _phases(
    distance_m: float, cfg: CohortConfig, traits: SubjectTraits, rng: np.random.Generator
) -> tuple[float, float, float, float]:
    """Reaction time, outward duration, hold and return duration of one movement, s."""
    rt = max(0.15, traits.reaction_time_s + cfg.reaction_time_sd_s * rng.standard_normal())
    out = reach_duration(distance_m, cfg, traits, rng)
    hold = max(0.05, traits.hold_s * (1.0 + cfg.hold_cv * rng.standard_normal()))
    back = reach_duration(distance_m, cfg, traits, rng) * cfg.return_duration_ratio
    return rt, out, hold, back


def _fit(
    phases: tuple[float, float, float, float], window_s: float
) -> tuple[float, float, float, float]:
    """Compress the movement (not the reaction time) so it ends within ``window_s``."""
    rt, out, hold, back = phases
    spare = window_s - rt
    total = out + hold + back
    if total <= spare:
        return phases
    k = spare / total
    return rt, out * k, hold * k, back * k


def make_plan(
    cfg: CohortConfig,
    protocol: str,
    session: str,
    traits: SubjectTraits,
    distances: dict[int, float],
    rng: np.random.Generator,
    stretch: FloatArray | None = None,
) -> Plan:
    """Cue and movement times of one session; ``distances`` rest-to-target in m;
    ``stretch`` (movements, 2) scales each outward and return duration (a stroke's shape)."""
    target = target_order(cfg, protocol, session, rng)
    rows = []
    t = cfg.rest_padding_s
    for i, tgt in enumerate(target):
        phases = _phases(distances[int(tgt)], cfg, traits, rng)
        if stretch is not None:
            rt, out, hold, back = phases
            phases = rt, out * float(stretch[i, 0]), hold, back * float(stretch[i, 1])
        if protocol == "P1":
            period = float(rng.uniform(*cfg.p1_cue_period_s))
            rt, out, hold, back = _fit(phases, period - 0.3)
            cue_off, next_t = t + cfg.p1_cue_display_s, t + period
        elif protocol == "P2":
            rt, out, hold, back = _fit(phases, cfg.p2_green_s - 0.05)
            cue_off, next_t = t + cfg.p2_green_s, t + cfg.p2_green_s + cfg.p2_red_s
        else:
            rt, out, _, back = phases
            hold = cfg.p3_touch_s
            cue_off = np.nan
            next_t = t + rt + out + hold + back + float(rng.uniform(*cfg.p3_pause_s))
        onset = t + rt
        rows.append((t, cue_off, onset, onset + out, onset + out + hold, onset + out + hold + back))
        t = next_t
    a = np.array(rows)
    end = max(float(a[:, 5].max()), float(np.nanmax(a[:, 1], initial=0.0)))
    return Plan(
        target=target,
        repetition=repetitions(target),
        cue_on_s=a[:, 0],
        cue_off_s=a[:, 1],
        onset_s=a[:, 2],
        reach_end_s=a[:, 3],
        return_start_s=a[:, 4],
        offset_s=a[:, 5],
        end_s=end + cfg.rest_padding_s,
    )
