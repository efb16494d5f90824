"""The simulated user of the closed loop (docs/closed_loop.md): body, targets and the
motor-control model, with no knowledge of the predictor.

The body is the study-2 MuJoCo arm (``drl.arm.build_mjcf``) scaled to a P3 subject's
segments, used kinematically: the user sets the three shoulder joints, the elbow comes from
its source (the user's own arm, a prosthesis, a locked joint), the wrist is straight. The
user plans minimum-jerk fingertip paths (Flash & Hogan 1985), sees the arm with a visual
delay, re-plans from what it sees, and moves the shoulder along the plan with damped least
squares on MuJoCo's fingertip Jacobian of the shoulder joints alone, within speed and range
limits, with signal-dependent motor noise (Harris & Wolpert 1998).
"""

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from synergy_elbow.angles import SHOULDER
from synergy_elbow.closed_loop.slices import ControlConfig
from synergy_elbow.cohort.geometry import layout_p3, p3_rest_angles
from synergy_elbow.cohort.head import head_posture
from synergy_elbow.cohort.params import CohortConfig
from synergy_elbow.cohort.recording import _joint_angles, _style_swivel  # the cohort's posture
from synergy_elbow.cohort.schedule import reach_duration
from synergy_elbow.cohort.traits import SubjectTraits, draw_traits
from synergy_elbow.drl.arm import JOINTS, ArmConfig, build_mjcf

FloatArray = NDArray[np.float64]
SHOULDER_JOINTS = SHOULDER


@dataclass
class User:
    """One simulated person: traits, targets (upright thorax frame), rest pose, arm."""

    traits: SubjectTraits
    cohort: CohortConfig
    targets: dict[int, FloatArray]
    rest_angles: dict[str, float]
    model: mujoco.MjModel
    data: mujoco.MjData = field(init=False)
    site: int = field(init=False)

    def __post_init__(self) -> None:
        self.data = mujoco.MjData(self.model)
        self.site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "fingertip")
        self._jac = np.zeros((3, self.model.nv))
        self.range_deg = {j: ArmConfig().range_deg[j] for j in JOINTS}
        self.rest_tip = self.tip(*self.rest())

    def _set(self, shoulder: FloatArray, elbow: FloatArray) -> None:
        q = dict(zip(SHOULDER_JOINTS, shoulder, strict=True)) | {"el_x": elbow[0], "el_y": elbow[1]}
        self.data.qpos[:] = np.deg2rad([q.get(j, 0.0) for j in JOINTS])
        mujoco.mj_kinematics(self.model, self.data)

    def tip(self, shoulder: FloatArray, elbow: FloatArray) -> FloatArray:
        """Fingertip (3,), thorax frame, m."""
        self._set(shoulder, elbow)
        return self.data.site_xpos[self.site].copy()

    def shoulder_jacobian(self, shoulder: FloatArray, elbow: FloatArray) -> FloatArray:
        """d fingertip / d (sh_x, sh_y, sh_z), m/rad (3, 3)."""
        self._set(shoulder, elbow)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_jacSite(self.model, self.data, self._jac, None, self.site)
        cols = [JOINTS.index(j) for j in SHOULDER_JOINTS]
        return self._jac[:, cols].copy()

    def rest(self) -> tuple[FloatArray, FloatArray]:
        """Rest shoulder (sh_x, sh_y, sh_z) and elbow (el_x, el_y), deg."""
        r = self.rest_angles
        return np.array([r[j] for j in SHOULDER_JOINTS]), np.array([r["el_x"], r["el_y"]])

    def intact_elbow(self, tip: FloatArray) -> FloatArray:
        """The elbow the user's own arm would have with the fingertip at ``tip``: the
        cohort's redundancy resolution (preferred swivel, palm-down pronation share)."""
        swivel = _style_swivel(self.cohort, "P3", self.traits, self.rest_tip, tip[None, :])
        angles = _joint_angles(self.cohort, self.traits, tip[None, :], swivel)
        return np.array([angles["el_x"][0], angles["el_y"][0]])

    def head(self, target: FloatArray | None) -> FloatArray:
        """Head angles (hd_x, hd_y, hd_z) looking at ``target`` (None: neutral), deg."""
        if target is None:
            return np.array([self.traits.head_neutral_pitch_deg, 0.0, 0.0])
        return head_posture(target, self.traits)

    def reach_time(self, distance_m: float, rng: np.random.Generator) -> float:
        """The cohort's Fitts-like duration of a reach, s."""
        return reach_duration(distance_m, self.cohort, self.traits, rng)


def make_user(cohort: CohortConfig, seed: int, subject: str, segments=None) -> User:
    """The P3 subject of the cohort (``segments``: the recording's own, when given)."""
    from dataclasses import replace

    traits = draw_traits(cohort, seed, "P3", subject)
    if segments is not None:
        traits = replace(traits, segments=segments)
    _, targets = layout_p3(cohort, traits)
    centre = np.asarray(traits.segments.shoulder, float)
    xml = build_mjcf(ArmConfig(), traits.segments, centre, targets)
    model = mujoco.MjModel.from_xml_string(xml)
    return User(traits, cohort, targets, p3_rest_angles(cohort, traits), model)


def min_jerk(tau: float) -> float:
    """``cohort.trajectory.minimum_jerk`` of one phase (scalar, for the per-frame loop)."""
    t = min(max(tau, 0.0), 1.0)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t * t)


class Planner:
    """Minimum-jerk fingertip plans, re-planned from the (delayed) view of the arm.

    A plan is the quintic of least jerk between two states (position, velocity,
    acceleration): from rest to the goal at rest at first (Flash & Hogan 1985), and at each
    re-plan from the fingertip where it is seen, **with the plan's current velocity and
    acceleration**, to the goal at rest: a corrective sub-movement that continues the one
    under way rather than restarting from rest (the superposition of sub-movements of Flash
    & Henis 1991; closed-loop reaching as superposed minimum-jerk sub-movements, Liao &
    Kirsch 2014)."""

    def __init__(self, start: FloatArray, goal: FloatArray, duration_s: float) -> None:
        self.goal = np.asarray(goal, float)
        self.end_s = duration_s
        zero = np.zeros_like(self.goal)
        self._from(np.asarray(start, float), zero, zero, 0.0, duration_s)

    def _from(self, p0: FloatArray, v0: FloatArray, a0: FloatArray, t0: float, T: float) -> None:
        """The quintic from (p0, v0, a0) at ``t0`` to (goal, 0, 0) ``T`` later, in the
        normalised time tau = (t - t0) / T: p = p0 + V tau + A/2 tau^2 + c3 tau^3 + c4 tau^4
        + c5 tau^5 with V = v0 T and A = a0 T^2."""
        self.t0, self.T = t0, max(T, 1e-3)
        d, V, A = self.goal - p0, v0 * self.T, a0 * self.T**2
        self._c = (
            p0,
            V,
            A / 2,
            10 * d - 6 * V - 1.5 * A,
            -15 * d + 8 * V + 1.5 * A,
            6 * d - 3 * V - 0.5 * A,
        )

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Planned position, velocity and acceleration at ``t`` (at rest at the goal after
        the plan's end)."""
        tau = (t - self.t0) / self.T
        if tau >= 1.0:
            zero = np.zeros_like(self.goal)
            return self.goal.copy(), zero, zero.copy()
        tau = max(tau, 0.0)
        p0, V, A2, c3, c4, c5 = self._c
        pos = p0 + tau * (V + tau * (A2 + tau * (c3 + tau * (c4 + tau * c5))))
        vel = V + tau * (2 * A2 + tau * (3 * c3 + tau * (4 * c4 + tau * 5 * c5)))
        acc = 2 * A2 + tau * (6 * c3 + tau * (12 * c4 + tau * 20 * c5))
        return pos, vel / self.T, acc / self.T**2

    def replan(self, seen: FloatArray, t: float, *, min_s: float) -> None:
        """A new sub-movement from where the fingertip is seen, at the plan's velocity and
        acceleration now, to the goal, ending at the original end time, or after ``min_s``
        for a correction after it."""
        _, v, a = self.state(t)
        self._from(np.asarray(seen, float), v, a, t, max(self.end_s - t, min_s))

    def at(self, t: float, dt: float) -> tuple[FloatArray, FloatArray]:
        """Planned position and velocity at ``t``."""
        pos, vel, _ = self.state(t)
        return pos, vel


def shoulder_step(
    user: User,
    shoulder: FloatArray,
    elbow_seen: FloatArray,
    velocity: FloatArray,
    *,
    cfg: ControlConfig,
    dt: float,
    rng: np.random.Generator,
) -> FloatArray:
    """The next shoulder angles: DLS on the shoulder Jacobian at the arm as the user
    believes it is (its shoulder now, the elbow as seen), speed and range limited, noisy."""
    J = user.shoulder_jacobian(shoulder, elbow_seen)
    lam2 = cfg.damping_m**2
    step = np.rad2deg(J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(3), velocity * dt))
    limit = cfg.max_speed_deg_s * dt
    step = np.clip(step, -limit, limit)
    step = step + cfg.motor_noise * np.abs(step) * rng.standard_normal(3)
    new = shoulder + step
    for k, j in enumerate(SHOULDER_JOINTS):
        lo, hi = user.range_deg[j]
        new[k] = min(max(new[k], lo), hi)
    return new
