"""Generation of one recording: plan -> fingertip path -> IK -> sensor model -> tables."""

import re
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from synergy_elbow.angles import ARM_ANGLES, ELBOW, HEAD
from synergy_elbow.cohort.geometry import LAYOUTS, p3_rest_angles, required_lean, to_thorax
from synergy_elbow.cohort.head import head_timeline
from synergy_elbow.cohort.ik import solve_arm, swivel_of
from synergy_elbow.cohort.noise import sensor_errors
from synergy_elbow.cohort.params import SESSIONS, CohortConfig
from synergy_elbow.cohort.schedule import Plan, make_plan, movement_count
from synergy_elbow.cohort.traits import (
    SubjectTraits,
    draw_traits,
    profile_rng,
    recording_rng,
)
from synergy_elbow.cohort.trajectory import (
    Excursion,
    hand_timeline,
    movement_index,
    path_bend,
    peak_speed_factor,
)
from synergy_elbow.kinematics import FloatArray, arm_points

GENERATOR_VERSION = "1"


@dataclass(frozen=True)
class Recording:
    """One synthetic session: samples (deg), cue events, metadata and hidden ground truth."""

    samples: pd.DataFrame
    events: pd.DataFrame
    meta: dict
    truth: pd.DataFrame


@dataclass(frozen=True)
class _Scene:
    """Rest and target fingertip positions (m) and trunk lean per target (deg)."""

    rest_w: FloatArray
    targets_w: dict[int, FloatArray]
    lean_deg: dict[int, float]
    targets_th: dict[int, FloatArray]


def _scene(cfg: CohortConfig, protocol: str, traits: SubjectTraits) -> _Scene:
    rest_w, targets_w = LAYOUTS[protocol](cfg, traits)
    hip = np.asarray(traits.hip_m)
    lean = {
        k: required_lean(p, traits, max_deg=cfg.max_trunk_lean_deg) for k, p in targets_w.items()
    }
    th = {k: to_thorax(p[None, :], np.array([lean[k]]), hip)[0] for k, p in targets_w.items()}
    return _Scene(rest_w, targets_w, lean, th)


def _scatter(sd_m: float, rng: np.random.Generator, protocol: str) -> FloatArray:
    """Endpoint scatter (3,), m; none vertically on the P1 table, which stops the finger."""
    v = sd_m * rng.standard_normal(3)
    if protocol == "P1":
        v[1] = 0.0
    return v


def _excursions(
    cfg: CohortConfig,
    protocol: str,
    traits: SubjectTraits,
    scene: _Scene,
    plan: Plan,
    rng: np.random.Generator,
) -> Excursion:
    """Draw the trial-to-trial spatial variability of every movement."""
    factor = cfg.amputee_variability_factor if traits.amputee else 1.0
    n = len(plan.target)
    rests = [scene.rest_w] + [
        scene.rest_w + _scatter(cfg.rest_sd_m, rng, protocol) for _ in range(n)
    ]
    ends = [
        scene.targets_w[int(t)] + _scatter(factor * cfg.endpoint_sd_m, rng, protocol)
        for t in plan.target
    ]
    bend_out, bend_back = [], []
    for i in range(n):
        for start, end, store in (
            (rests[i], ends[i], bend_out),
            (ends[i], rests[i + 1], bend_back),
        ):
            lateral = traits.curvature_bias + cfg.curvature_trial_sd * rng.standard_normal()
            vertical = cfg.curvature_trial_sd * rng.standard_normal()
            if protocol == "P1":
                vertical = max(
                    0.0, traits.lift_bias * (1.0 + cfg.table_lift_cv * rng.standard_normal())
                )
            store.append(path_bend(start, end, lateral, vertical))
    return Excursion(
        rest_before=np.array(rests[:-1]),
        endpoint=np.array(ends),
        rest_after=np.array(rests[1:]),
        bend_out=np.array(bend_out),
        bend_back=np.array(bend_back),
        lean_deg=np.array([scene.lean_deg[int(t)] for t in plan.target]),
        swivel_noise_deg=factor * cfg.swivel_trial_sd_deg * rng.standard_normal(n),
    )


def _shapes(
    cfg: CohortConfig, traits: SubjectTraits, n: int, rng: np.random.Generator
) -> FloatArray | None:
    """Skew and peakedness of the speed profile of every stroke (n, 2 strokes, 2), the
    subject's own plus trial scatter; None where the cohort's strokes are all minimum jerk."""
    spread = (
        cfg.speed_skew_mean,
        cfg.speed_skew_subject_sd,
        cfg.speed_skew_trial_sd,
        cfg.speed_peakedness_mean,
        cfg.speed_peakedness_subject_sd,
        cfg.speed_peakedness_trial_sd,
    )
    if not any(spread):
        return None
    mean = np.array([traits.speed_skew, traits.speed_peakedness])
    sd = np.array([cfg.speed_skew_trial_sd, cfg.speed_peakedness_trial_sd])
    return mean + sd * rng.standard_normal((n, 2, 2))


def _misses(
    cfg: CohortConfig, protocol: str, exc: Excursion, rng: np.random.Generator
) -> FloatArray | None:
    """Where each outward reach's primary sub-movement lands relative to the target (n, 3),
    m: short of it (or past it) along the path and off it sideways (and vertically, except
    on the P1 table, which the finger slides on); None: every reach is one stroke."""
    mean, along_sd, across_sd = (
        cfg.correction_undershoot_mean,
        cfg.correction_undershoot_sd,
        cfg.correction_lateral_sd,
    )
    if not any((mean, along_sd, across_sd)):
        return None
    out = []
    for start, end in zip(exc.rest_before, exc.endpoint, strict=True):
        along = mean + along_sd * rng.standard_normal()
        side, up = across_sd * rng.standard_normal(2)
        up = 0.0 if protocol == "P1" else up
        out.append(path_bend(start, end, side, up) - along * (end - start))
    return np.array(out)


def _rest_swivel(
    cfg: CohortConfig, protocol: str, traits: SubjectTraits, rest_w: FloatArray
) -> float:
    """Swivel at rest: the subject's preference, or that of the P3 rest pose."""
    if protocol != "P3":
        return traits.swivel_rest_deg
    points = arm_points(p3_rest_angles(cfg, traits), traits.segments)
    return float(swivel_of(rest_w[None, :], points["elbow"][None, :], traits.segments)[0])


def _style_swivel(
    cfg: CohortConfig, protocol: str, traits: SubjectTraits, rest_w: FloatArray, tip_th: FloatArray
) -> FloatArray:
    """Preferred swivel (N,) in deg: linear in fingertip position and reach distance."""
    shoulder = np.asarray(traits.segments.shoulder)
    reach = np.linalg.norm(tip_th - shoulder, axis=1) - np.linalg.norm(rest_w - shoulder)
    return (
        _rest_swivel(cfg, protocol, traits, rest_w)
        + (tip_th - rest_w) @ np.asarray(traits.swivel_gradient_deg_per_m)
        + traits.swivel_distance_deg_per_m * reach
    )


def soft_limit(x: FloatArray, lo: float, hi: float, *, margin: float = 5.0) -> FloatArray:
    """Smoothly saturate ``x`` into ``(lo, hi)``; identity well inside, deg."""
    return (
        x
        - margin * np.logaddexp(0.0, (x - hi) / margin)
        + margin * np.logaddexp(0.0, (lo - x) / margin)
    )


def _joint_angles(
    cfg: CohortConfig, traits: SubjectTraits, tip_th: FloatArray, swivel_deg: FloatArray
) -> dict[str, FloatArray]:
    """Arm angles (deg) of the fingertip path under the subject's posture style."""
    out = solve_arm(tip_th, traits.segments, swivel_deg)
    el_x = traits.pronation_fraction * out.pop("el_x_palm_down") + traits.pronation_offset_deg
    return {**out, "el_x": soft_limit(el_x, *cfg.pronation_limits_deg)}


def arm_posture(
    cfg: CohortConfig,
    protocol: str,
    traits: SubjectTraits,
    rest_w: FloatArray,
    tip_th: FloatArray,
    /,
    *,
    swivel_offset_deg: FloatArray | float = 0.0,
) -> dict[str, FloatArray]:
    """The subject's arm angles (deg; ``sh_x`` ... ``el_y``, each (N,)) with the fingertip at
    ``tip_th`` (N, 3), m, thorax frame: the cohort's redundancy resolution. The swivel is
    the subject's preference (linear in fingertip position and reach distance from the rest
    position ``rest_w``, m) plus ``swivel_offset_deg`` (a recording's trial-to-trial
    noise); the pronation the subject's share of the palm-down pose, softly limited. A
    recording's angles before sensor noise, and the closed loop's intact elbow."""
    swivel = _style_swivel(cfg, protocol, traits, rest_w, tip_th) + swivel_offset_deg
    return _joint_angles(cfg, traits, tip_th, swivel)


def generate_recording(
    protocol: str, subject: str, session: str, *, cfg: CohortConfig, seed: int
) -> Recording:
    """Generate one recording of the synthetic cohort; deterministic in its arguments."""
    _check(cfg, protocol, subject, session)
    traits = draw_traits(cfg, seed, protocol, subject)
    rng = recording_rng(seed, protocol, subject, session)
    scene = _scene(cfg, protocol, traits)
    distances = {k: float(np.linalg.norm(p - scene.rest_w)) for k, p in scene.targets_w.items()}
    shape_rng = profile_rng(seed, protocol, subject, session)
    shapes = _shapes(cfg, traits, movement_count(cfg, protocol, session), shape_rng)
    stretch = None
    if shapes is not None:
        stretch = np.array([[peak_speed_factor(*ab) for ab in row] for row in shapes])
        stretch = stretch**cfg.speed_shape_keeps_peak
    plan = make_plan(cfg, protocol, session, traits, distances, rng, stretch)
    exc = _excursions(cfg, protocol, traits, scene, plan, rng)
    misses = _misses(cfg, protocol, exc, shape_rng)
    exc = replace(exc, shape=shapes, miss=misses, correction_share=cfg.correction_duration_fraction)
    time_s = np.arange(int(round(plan.end_s * cfg.fs_hz))) / cfg.fs_hz
    pos_w, weight = hand_timeline(time_s, plan, exc)
    index = movement_index(time_s, plan)
    tip_th = to_thorax(pos_w, exc.lean_deg[index] * weight, np.asarray(traits.hip_m))
    angles = arm_posture(
        cfg,
        protocol,
        traits,
        scene.rest_w,
        tip_th,
        swivel_offset_deg=exc.swivel_noise_deg[index] * weight,
    )
    columns = list(ARM_ANGLES)
    if protocol == "P3":
        head = head_timeline(time_s, plan, scene.targets_th, traits)
        angles.update({name: head[:, j] for j, name in enumerate(HEAD)})
        columns += list(HEAD)
    white = float(rng.uniform(*cfg.sensor_noise_deg))
    noise, slow = sensor_errors(
        time_s,
        len(columns),
        white_deg=white,
        deg_per_sqrt_min=cfg.drift_deg_per_sqrt_min,
        knot_s=cfg.drift_knot_s,
        rng=rng,
        parts=True,
    )
    if cfg.avatar_feedback.get(protocol, False):
        # The subject sees the avatar (the suit's angles, drift included) and touches the
        # virtual target with it: the real arm takes up the drift as the reach closes in,
        # so the recorded angles at contact are those of the avatar on the target.
        slow = slow * (1.0 - weight)[:, None]
    errors = noise + slow
    data = {"time_s": time_s} | {c: angles[c] + errors[:, j] for j, c in enumerate(columns)}
    if traits.amputee:
        data = {k: v for k, v in data.items() if k not in ELBOW}
    meta = _meta(cfg, protocol, subject, session, seed, traits, scene, white)
    return Recording(pd.DataFrame(data), _events(plan), meta, _truth(plan, scene))


def _check(cfg: CohortConfig, protocol: str, subject: str, session: str) -> None:
    if protocol not in SESSIONS:
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {sorted(SESSIONS)}")
    if session not in SESSIONS[protocol]:
        raise ValueError(f"protocol {protocol} has sessions {SESSIONS[protocol]}, not {session!r}")
    # the id's form, not the cohort's counts: a rule's cohort slice leaves the counts out
    # (a new subject must not re-generate the others' recordings)
    if not re.fullmatch(r"[SA]\d{2,}", subject):
        raise ValueError(
            f"subject {subject!r}: a synthetic subject id is S<nn> (able-bodied) or A<nn> (amputee)"
        )


def _events(plan: Plan) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "cue_on_s": plan.cue_on_s.astype(float),
            "cue_off_s": plan.cue_off_s.astype(float),
            "target": plan.target.astype(int),
            "repetition": plan.repetition.astype(int),
        }
    )


def _truth(plan: Plan, scene: _Scene) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "target": plan.target.astype(int),
            "repetition": plan.repetition.astype(int),
            "onset_s": plan.onset_s,
            "offset_s": plan.offset_s,
            "reach_end_s": plan.reach_end_s,
            "return_start_s": plan.return_start_s,
            "trunk_lean_deg": [scene.lean_deg[int(t)] for t in plan.target],
        }
    )


def _vec(v: FloatArray) -> list[float]:
    return [round(float(x), 6) for x in v]


def _meta(
    cfg: CohortConfig,
    protocol: str,
    subject: str,
    session: str,
    seed: int,
    traits: SubjectTraits,
    scene: _Scene,
    white_deg: float,
) -> dict:
    seg = traits.segments
    return {
        "protocol": protocol,
        "subject": subject,
        "session": session,
        "fs_hz": cfg.fs_hz,
        "amputee": traits.amputee,
        "seed": int(seed),
        "generator": "synergy_elbow.cohort",
        "generator_version": GENERATOR_VERSION,
        "stature_m": round(traits.stature_m, 6),
        "segments": {
            "upper_arm_m": seg.upper_arm_m,
            "forearm_m": seg.forearm_m,
            "hand_m": seg.hand_m,
            "shoulder": list(seg.shoulder),
        },
        "wrist": "straight (wr_dev = wr_flex = 0)",
        "targets": {str(k): _vec(v) for k, v in scene.targets_th.items()},
        "rest": _vec(scene.rest_w),
        "targets_world": {str(k): _vec(v) for k, v in scene.targets_w.items()},
        "trunk_lean_deg": {str(k): round(v, 4) for k, v in scene.lean_deg.items()},
        "hip": list(traits.hip_m),
        "sensor_noise_deg": round(white_deg, 4),
        "style": {
            "swivel_rest_deg": traits.swivel_rest_deg,
            "swivel_gradient_deg_per_m": list(traits.swivel_gradient_deg_per_m),
            "swivel_distance_deg_per_m": traits.swivel_distance_deg_per_m,
            "pronation_offset_deg": traits.pronation_offset_deg,
            "pronation_fraction": traits.pronation_fraction,
            "speed_factor": traits.speed_factor,
            "comfortable_reach": traits.comfortable_reach,
        },
        "notes": "targets: fingertip at contact in the (possibly leaning) thorax frame; "
        "targets_world: same in the upright rest thorax frame",
    }
