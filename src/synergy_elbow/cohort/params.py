"""Configuration of the embedded synthetic cohort (SPEC §3 protocols).

Every modelling knob is a field here with its unit; ``docs/cohort.md`` gives the source or
the reason for each default.
"""

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

Protocol = Literal["P1", "P2", "P3"]
Count = Annotated[int, Field(ge=0)]  # a number of subjects
Range = tuple[float, float]

SESSIONS: dict[str, tuple[str, ...]] = {"P1": ("d1", "d2"), "P2": ("s1", "s2"), "P3": ("s1",)}
PROTOCOL_TARGETS: dict[str, tuple[int, ...]] = {p: tuple(range(1, 9)) for p in SESSIONS}
"""Each protocol's target numbers (SPEC §3: eight targets each, numbered as the cohort's
layouts in ``cohort/geometry.py``); cue events, sidecars and the config name only these."""


def _f(default: Any, description: str) -> Any:
    """A field with a default and a description (unit in the text)."""
    return Field(default=default, description=description)


class CohortConfig(BaseModel):
    """All parameters of the synthetic human reaching cohort."""

    model_config = ConfigDict(extra="forbid")

    # --- cohort -------------------------------------------------------------------------
    subjects: dict[Protocol, Count] = _f(
        {"P1": 14, "P2": 6, "P3": 6}, "able-bodied subjects per protocol (count)"
    )
    amputees: dict[Protocol, Count] = _f(
        {"P1": 0, "P2": 0, "P3": 1}, "transhumeral amputees per protocol (count), ids A01..."
    )
    fs_hz: float = _f(120.0, "sampling rate of the recordings, Hz (SPEC §2)")
    rest_padding_s: float = _f(
        1.0, "rest recorded before the first cue and after the last movement, s"
    )

    # --- anthropometry (Winter 2009, Fig. 4.1 segment lengths as fractions of stature) ---
    stature_mean_m: float = _f(1.72, "population mean stature, m")
    stature_sd_m: float = _f(0.09, "population SD of stature (mixed sexes), m")
    stature_range_m: Range = _f((1.50, 1.95), "stature clipped to this range, m")
    upper_arm_fraction: float = _f(0.186, "upper arm length / stature (Winter 2009)")
    forearm_fraction: float = _f(0.146, "forearm length / stature (Winter 2009)")
    hand_fraction: float = _f(0.108, "hand length / stature (Winter 2009)")
    segment_cv: float = _f(
        0.04, "individual scatter of each segment fraction, coefficient of variation (-)"
    )
    shoulder_fraction: tuple[float, float, float] = _f(
        (-0.02, -0.025, 0.115),
        "glenohumeral centre in the thorax frame (origin at the sternal notch) / stature (-)",
    )
    hip_below_shoulder_fraction: float = _f(
        0.29, "trunk-lean pivot (hip) below the thorax origin / stature (-)"
    )

    # --- timing (Fitts-like durations, minimum-jerk profiles) ----------------------------
    reaction_time_s: Range = _f((0.25, 0.40), "per-subject mean reaction time range, s")
    reaction_time_sd_s: float = _f(0.05, "trial-to-trial SD of the reaction time, s")
    fitts_a_s: float = _f(0.25, "Fitts intercept of the reach duration, s")
    fitts_b_s_per_bit: float = _f(0.17, "Fitts slope of the reach duration, s/bit")
    target_width_m: float = _f(0.03, "effective target width in Fitts' index, m")
    speed_factor_sd: float = _f(0.22, "per-subject log-SD of the duration scale (-)")
    duration_cv: float = _f(0.05, "trial-to-trial coefficient of variation of durations (-)")
    return_duration_ratio: float = _f(1.05, "return duration / outward duration (-)")
    hold_s: Range = _f((0.15, 0.35), "per-subject mean hold (touch) time at the target, s")
    hold_cv: float = _f(0.2, "trial-to-trial coefficient of variation of the hold (-)")
    speed_skew_mean: float = _f(
        0.3,
        "population mean skew of every stroke's speed profile, the time warp "
        "tau + skew tau (1 - tau) of the minimum-jerk progress (0: symmetric; + peak "
        "earlier, longer deceleration) (-)",
    )
    speed_skew_subject_sd: float = _f(0.2, "between-subject SD of the speed-profile skew (-)")
    speed_skew_trial_sd: float = _f(0.15, "trial-to-trial SD of the speed-profile skew (-)")
    speed_peakedness_mean: float = _f(
        0.1,
        "population mean share of minimum snap blended into the minimum-jerk progress "
        "(0: minimum jerk; 1: minimum snap, a sharper peak; negative: flatter), kept "
        "within -4/3..1 where the speed stays single-peaked (-)",
    )
    speed_peakedness_subject_sd: float = _f(
        0.5, "between-subject SD of the speed-profile peakedness (-)"
    )
    speed_peakedness_trial_sd: float = _f(
        0.4, "trial-to-trial SD of the speed-profile peakedness (-)"
    )
    speed_shape_keeps_peak: float = _f(
        1.0,
        "how far a stroke's shape keeps the peak speed of the planned minimum-jerk stroke: "
        "its duration is scaled by (its peak / minimum jerk's peak) to this power (1: the "
        "peak speed stays, the duration changes; 0: the duration stays) (-)",
    )

    # --- hand path --------------------------------------------------------------------------
    curvature_bias_sd: float = _f(
        0.03,
        "per-subject lateral path-curvature bias, SD as a fraction of the movement distance (-)",
    )
    curvature_trial_sd: float = _f(0.03, "trial-to-trial curvature SD, fraction of distance")
    table_lift_fraction: Range = _f(
        (0.05, 0.30),
        "per-subject mean lift of the hand off the table in P1, fraction of distance (-)",
    )
    table_lift_cv: float = _f(
        0.2, "trial-to-trial coefficient of variation of the P1 table lift (-)"
    )
    correction_undershoot_mean: float = _f(
        0.05,
        "population mean miss of the outward reach's primary sub-movement along the path, "
        "fraction of the distance (+ short of the target), taken up by a corrective "
        "sub-movement that ends with the reach (0 with the SDs 0: one stroke) (-)",
    )
    correction_undershoot_sd: float = _f(
        0.035, "trial-to-trial SD of the primary sub-movement's miss along the path, fraction (-)"
    )
    correction_lateral_sd: float = _f(
        0.03,
        "trial-to-trial SD of the primary sub-movement's miss across the path (sideways; "
        "and vertically, except on the P1 table), fraction of the distance (-)",
    )
    correction_duration_fraction: float = _f(
        0.35, "duration of the corrective sub-movement / duration of the reach (-)"
    )
    endpoint_sd_m: float = _f(0.006, "trial-to-trial fingertip endpoint SD per axis, m")
    rest_sd_m: float = _f(0.004, "trial-to-trial SD of the returned rest position per axis, m")

    # --- posture style (redundancy resolution) ------------------------------------------
    swivel_rest_deg: dict[Protocol, float] = _f(
        {"P1": 20.0, "P2": 25.0, "P3": 0.0},
        "population mean elbow swivel at the rest point (P3: taken from the rest pose), deg",
    )
    swivel_subject_sd_deg: float = _f(8.0, "between-subject SD of the swivel at rest, deg")
    swivel_gradient_deg_per_m: tuple[float, float, float] = _f(
        (0.0, 40.0, -40.0),
        "population mean swivel change per metre of fingertip displacement along thorax "
        "x, y, z (forward, up, right), deg/m",
    )
    swivel_distance_deg_per_m: float = _f(
        -60.0,
        "population mean swivel change per metre of shoulder-fingertip distance "
        "(negative: the elbow rises sideways when the hand comes close), deg/m",
    )
    swivel_gradient_sd_deg_per_m: float = _f(15.0, "between-subject SD of each gradient, deg/m")
    swivel_trial_sd_deg: float = _f(3.0, "trial-to-trial SD of the swivel at the target, deg")
    pronation_offset_sd_deg: float = _f(
        8.0, "between-subject SD of the forearm pronation offset from palm-down, deg"
    )
    pronation_limits_deg: Range = _f(
        (-80.0, 80.0),
        "supination (-) and pronation (+) limits "
        "of the forearm, soft-saturated (AAOS normal ROM), deg",
    )
    pronation_fraction_p3: Range = _f(
        (0.4, 0.8), "P3 per-subject fraction of the palm-down pronation that is adopted (-)"
    )
    comfortable_reach: Range = _f(
        (0.85, 0.93),
        "per-subject fraction of full arm length beyond which the trunk leans forward (-)",
    )
    max_trunk_lean_deg: float = _f(35.0, "upper bound of the forward trunk lean, deg")

    # --- sensor model ------------------------------------------------------------------------
    sensor_noise_deg: Range = _f(
        (0.05, 0.2), "per-recording white (frame-to-frame jitter) noise SD range, deg"
    )
    drift_deg_per_sqrt_min: float = _f(1.5, "random-walk drift of each angle, deg/sqrt(min)")
    drift_knot_s: float = _f(1.0, "knot spacing of the smooth drift, s")
    avatar_feedback: dict[Protocol, bool] = _f(
        {"P1": False, "P2": False, "P3": True},
        "the protocol's targets are virtual and touched by the avatar the suit drives: the "
        "subject steers the avatar, so the drift is compensated in proportion to the reach",
    )
    amputee_variability_factor: float = _f(
        2.0, "amputee: factor on swivel and endpoint trial variability (-)"
    )

    # --- P1 table grid -----------------------------------------------------------------------
    p1_grid_m: float = _f(0.40, "side of the square table grid, m")
    p1_rest_forward_fraction: float = _f(
        0.40, "rest point forward of the shoulder / arm length (-)"
    )
    p1_grid_lateral_fraction: float = _f(
        0.5, "grid centre lateral position / shoulder lateral offset (0 = body midline) (-)"
    )
    p1_table_below_shoulder_m: Range = _f(
        (0.24, 0.32), "per-subject table-top height below the shoulder, m"
    )
    p1_d1_repetitions: int = _f(15, "dataset 1 repetitions per target (count)")
    p1_d2_movements: int = _f(35, "dataset 2 movements towards random targets (count)")
    p1_cue_period_s: Range = _f((3.0, 4.0), "automatic cue interval, uniform range, s")
    p1_cue_display_s: float = _f(2.0, "time the target number stays on the screen, s")

    # --- P2 circle -----------------------------------------------------------------------
    p2_diameter_m: float = _f(0.5, "diameter of the horizontal target circle, m")
    p2_centre_forward_fraction: float = _f(
        0.6, "circle centre forward of the shoulder / arm length (-)"
    )
    p2_centre_below_fraction: float = _f(0.35, "circle plane below the shoulder / arm length")
    p2_centre_lateral_m: float = _f(-0.05, "circle centre lateral offset from the shoulder, m")
    p2_green_s: float = _f(2.0, "green cue: reach out, touch and return, s")
    p2_red_s: float = _f(5.0, "red cue: wait at the centre, s")
    p2_repetitions: int = _f(4, "repetitions per target and session (count)")

    # --- P3 3D workspace ---------------------------------------------------------------------
    p3_repetitions: int = _f(5, "repetitions per target (count)")
    p3_distance_fraction: Range = _f(
        (0.6, 0.85), "near and far target distance from the shoulder / arm length (-)"
    )
    p3_azimuth_deg: Range = _f(
        (-35.0, 30.0), "left and right target azimuth from the shoulder (+ lateral), deg"
    )
    p3_elevation_deg: Range = _f(
        (-35.0, 15.0), "low and high target elevation from the shoulder, deg"
    )
    p3_rest_elbow_deg: float = _f(90.0, "rest pose elbow flexion, deg")
    p3_rest_jitter_deg: float = _f(5.0, "between-subject SD of the rest pose angles, deg")
    p3_pause_s: Range = _f((1.0, 2.0), "pause at rest before the next target appears, s")
    p3_touch_s: float = _f(0.1, "contact time before the touched target disappears, s")
    gaze_lead_s: Range = _f((0.10, 0.20), "per-subject lead of the gaze shift over hand onset, s")
    head_gain: Range = _f(
        (0.5, 0.8), "per-subject fraction of the gaze shift done by the head (yaw and pitch) (-)"
    )
    head_roll_gain_sd: float = _f(
        0.1, "between-subject SD of the head roll per degree of head yaw (-)"
    )
    head_duration_s: Range = _f((0.4, 0.6), "per-subject duration of a head turn, s")
    head_neutral_pitch_deg: Range = _f((-15.0, -5.0), "per-subject resting head pitch, deg")


def subject_ids(cfg: CohortConfig, protocol: str) -> list[str]:
    """Subject ids of one protocol: ``S01``... then amputees ``A01``..."""
    able = [f"S{i:02d}" for i in range(1, cfg.subjects.get(protocol, 0) + 1)]
    amputees = [f"A{i:02d}" for i in range(1, cfg.amputees.get(protocol, 0) + 1)]
    return able + amputees
