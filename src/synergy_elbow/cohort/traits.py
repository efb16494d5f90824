"""Per-subject traits (body and movement style) and the seeding scheme.

Traits depend on ``(seed, protocol, subject)`` only, so a subject keeps the same body and
style in every session and regenerating one subject never depends on another.
"""

import zlib
from dataclasses import dataclass

import numpy as np

from synergy_elbow.cohort.params import CohortConfig
from synergy_elbow.kinematics import ArmSegments


def _key(text: str) -> int:
    """Stable 32-bit integer of a string (Python's ``hash`` is salted per process)."""
    return zlib.crc32(text.encode("utf-8"))


def subject_rng(seed: int, protocol: str, subject: str) -> np.random.Generator:
    """Generator of one subject's traits."""
    return np.random.default_rng(np.random.SeedSequence([seed, _key(protocol), _key(subject)]))


def profile_rng(seed: int, protocol: str, subject: str, session: str) -> np.random.Generator:
    """Generator of one recording's speed-profile shapes: a stream of its own, so that
    shaping the profiles leaves every other draw of the recording as it was."""
    entropy = [seed, _key(protocol), _key(subject), _key(session), _key("speed profile")]
    return np.random.default_rng(np.random.SeedSequence(entropy))


def recording_rng(seed: int, protocol: str, subject: str, session: str) -> np.random.Generator:
    """Generator of one recording (trial variability, schedule, sensor noise)."""
    entropy = [seed, _key(protocol), _key(subject), _key(session)]
    return np.random.default_rng(np.random.SeedSequence(entropy))


@dataclass(frozen=True)
class SubjectTraits:
    """Body and style of one simulated person (units in the names)."""

    subject: str
    amputee: bool
    stature_m: float
    segments: ArmSegments
    hip_m: tuple[float, float, float]
    reaction_time_s: float
    speed_factor: float
    hold_s: float
    curvature_bias: float
    lift_bias: float
    swivel_rest_deg: float
    swivel_gradient_deg_per_m: tuple[float, float, float]
    swivel_distance_deg_per_m: float
    pronation_offset_deg: float
    pronation_fraction: float
    comfortable_reach: float
    table_below_shoulder_m: float
    rest_jitter_deg: tuple[float, float, float]
    gaze_lead_s: float
    head_gain_yaw: float
    head_gain_pitch: float
    head_roll_gain: float
    head_duration_s: float
    head_neutral_pitch_deg: float
    speed_skew: float = 0.0
    speed_peakedness: float = 0.0


def _segments(cfg: CohortConfig, rng: np.random.Generator) -> tuple[float, ArmSegments]:
    """Stature and segment lengths: Winter (2009) fractions with individual scatter."""
    lo, hi = cfg.stature_range_m
    stature = float(np.clip(rng.normal(cfg.stature_mean_m, cfg.stature_sd_m), lo, hi))
    fractions = np.array([cfg.upper_arm_fraction, cfg.forearm_fraction, cfg.hand_fraction])
    lengths = stature * fractions * (1.0 + cfg.segment_cv * rng.standard_normal(3))
    shoulder = tuple(float(v) for v in stature * np.asarray(cfg.shoulder_fraction))
    segments = ArmSegments(*(float(v) for v in lengths), shoulder=shoulder)
    return stature, segments


def _uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return float(rng.uniform(*bounds))


def draw_traits(cfg: CohortConfig, seed: int, protocol: str, subject: str) -> SubjectTraits:
    """Draw one subject's traits; deterministic in ``(seed, protocol, subject)``."""
    rng = subject_rng(seed, protocol, subject)
    stature, segments = _segments(cfg, rng)
    gradient = np.asarray(cfg.swivel_gradient_deg_per_m) + (
        cfg.swivel_gradient_sd_deg_per_m * rng.standard_normal(3)
    )
    pron_frac = _uniform(rng, cfg.pronation_fraction_p3) if protocol == "P3" else 1.0
    return SubjectTraits(
        subject=subject,
        amputee=subject.startswith("A"),
        stature_m=stature,
        segments=segments,
        hip_m=(0.0, -cfg.hip_below_shoulder_fraction * stature, 0.0),
        reaction_time_s=_uniform(rng, cfg.reaction_time_s),
        speed_factor=float(np.exp(cfg.speed_factor_sd * rng.standard_normal())),
        hold_s=_uniform(rng, cfg.hold_s),
        curvature_bias=float(cfg.curvature_bias_sd * rng.standard_normal()),
        lift_bias=_uniform(rng, cfg.table_lift_fraction),
        swivel_rest_deg=float(
            cfg.swivel_rest_deg[protocol] + cfg.swivel_subject_sd_deg * rng.standard_normal()
        ),
        swivel_gradient_deg_per_m=tuple(float(g) for g in gradient),
        swivel_distance_deg_per_m=float(
            cfg.swivel_distance_deg_per_m + cfg.swivel_gradient_sd_deg_per_m * rng.standard_normal()
        ),
        pronation_offset_deg=float(cfg.pronation_offset_sd_deg * rng.standard_normal()),
        pronation_fraction=pron_frac,
        comfortable_reach=_uniform(rng, cfg.comfortable_reach),
        table_below_shoulder_m=_uniform(rng, cfg.p1_table_below_shoulder_m),
        rest_jitter_deg=tuple(float(v) for v in cfg.p3_rest_jitter_deg * rng.standard_normal(3)),
        gaze_lead_s=_uniform(rng, cfg.gaze_lead_s),
        head_gain_yaw=_uniform(rng, cfg.head_gain),
        head_gain_pitch=_uniform(rng, cfg.head_gain),
        head_roll_gain=float(cfg.head_roll_gain_sd * rng.standard_normal()),
        head_duration_s=_uniform(rng, cfg.head_duration_s),
        head_neutral_pitch_deg=_uniform(rng, cfg.head_neutral_pitch_deg),
        # drawn last, so that every trait above is the same whatever these SDs are
        speed_skew=float(cfg.speed_skew_mean + cfg.speed_skew_subject_sd * rng.standard_normal()),
        speed_peakedness=float(
            cfg.speed_peakedness_mean + cfg.speed_peakedness_subject_sd * rng.standard_normal()
        ),
    )
