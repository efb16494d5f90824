"""The simulated user of the closed loop (docs/closed_loop.md): body, targets and the
motor-control model, with no knowledge of the predictor.

The body is the study-2 MuJoCo arm (``drl.arm.build_mjcf``) scaled to a P3 subject's
segments, used kinematically, on a seated trunk: the user sets the three shoulder joints
and the trunk's flexion, lateral bending and axial rotation about the hip (the cohort's
lean pivot), which move the shoulder's base; the elbow comes from its source (the user's own
arm, a prosthesis, a locked joint), the wrist is straight. The user plans minimum-jerk
fingertip paths (Flash & Hogan 1985), sees the arm with a visual delay, re-plans from what
it sees, and moves the body along the plan with damped least squares weighted by each
joint's effort (the segments' kinetic energy: the trunk carries the head, the arms and the
trunk, so it moves only where the shoulder cannot), within speed and range limits, with
signal-dependent motor noise (Harris & Wolpert 1998); where the task leaves the trunk free,
it returns upright.
"""

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from synergy_elbow.angles import ELBOW, SHOULDER
from synergy_elbow.closed_loop.slices import ControlConfig
from synergy_elbow.cohort.geometry import layout_p3, p3_rest_angles
from synergy_elbow.cohort.head import head_posture
from synergy_elbow.cohort.params import CohortConfig
from synergy_elbow.cohort.point import PointElbow
from synergy_elbow.cohort.schedule import reach_duration
from synergy_elbow.cohort.traits import SubjectTraits, draw_traits
from synergy_elbow.drl.arm import JOINTS, ArmConfig, build_mjcf

FloatArray = NDArray[np.float64]
SHOULDER_JOINTS = SHOULDER
TRUNK_JOINTS = ("tr_flex", "tr_bend", "tr_rot")
"""Trunk flexion (forward +, about the thorax's lateral Z axis), lateral bending (to the
right +, about the anterior X axis) and axial rotation (right shoulder forward +, about the
vertical Y axis), deg, applied about the hip in that order (``trunk_matrix``)."""
# Winter (2009), Biomechanics and motor control of human movement, Table 4.1: segment mass
# (share of body mass) and centre of mass (share of the segment's length from its proximal end)
WINTER_MASS = {"upper_arm": 0.028, "forearm": 0.016, "hand": 0.006, "hat": 0.678}
WINTER_COM = {"upper_arm": 0.436, "forearm": 0.430, "hand": 0.506, "hat": 0.626}


def trunk_matrix(trunk_deg: FloatArray) -> FloatArray:
    """Thorax-to-world rotation of the trunk angles (``TRUNK_JOINTS``):
    ``Ry(tr_rot) Rx(tr_bend) Rz(-tr_flex)``; all zeros is upright (the world is the upright
    thorax frame; a forward flexion is ``cohort.geometry.lean_matrix``'s lean)."""
    return trunk_axes(trunk_deg)[0]


def trunk_axes(trunk_deg: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``trunk_matrix`` R and the world axes (3, 3; columns tr_flex, tr_bend, tr_rot) its
    angles turn about: d (R p) / d angle = axis x (R p) per rad. The product of the three
    rotations written out, and its exact derivative (the rotation axis of each factor,
    carried through the factors to its left): no finite differences."""
    flex, bend, rot = (math.radians(float(a)) for a in trunk_deg)
    cz, sz = math.cos(-flex), math.sin(-flex)
    cx, sx = math.cos(bend), math.sin(bend)
    cy, sy = math.cos(rot), math.sin(rot)
    rotation = np.array(
        [
            [cy * cz + sy * sx * sz, sy * sx * cz - cy * sz, sy * cx],
            [cx * sz, cx * cz, -sx],
            [cy * sx * sz - sy * cz, sy * sz + cy * sx * cz, cy * cx],
        ]
    )
    # Ry Rx Rz(-flex): flexion about -(R z), bending about Ry x, rotation about y
    axes = np.array([[-sy * cx, cy, 0.0], [sx, 0.0, 1.0], [-cy * cx, -sy, 0.0]])
    return rotation, axes


def effort_weights(traits: SubjectTraits, *, trunk_effort: float) -> FloatArray:
    """Per-joint effort of a unit rotation (sh_x, sh_y, sh_z, tr_flex, tr_bend, tr_rot),
    relative to the shoulder's: each segment chain's point-mass moment about its joint
    (Winter's masses and centres; the arm straight), so the weighted least-squares step is
    the one of least kinetic energy (Khatib 1987). The trunk carries the head, the arms and
    the trunk (HAT) about the hip; ``trunk_effort`` scales it."""
    seg = traits.segments
    ua, fa, hd = seg.upper_arm_m, seg.forearm_m, seg.hand_m
    arm = (
        WINTER_MASS["upper_arm"] * (WINTER_COM["upper_arm"] * ua) ** 2
        + WINTER_MASS["forearm"] * (ua + WINTER_COM["forearm"] * fa) ** 2
        + WINTER_MASS["hand"] * (ua + fa + WINTER_COM["hand"] * hd) ** 2
    )
    hip_to_shoulder = float(np.linalg.norm(np.subtract(seg.shoulder, traits.hip_m)))
    hat = WINTER_MASS["hat"] * (WINTER_COM["hat"] * hip_to_shoulder) ** 2
    return np.array([1.0, 1.0, 1.0, *[trunk_effort * hat / arm] * 3])


UPRIGHT = np.zeros(3)
_MUJOCO_COLUMNS = [JOINTS.index(j) for j in (*SHOULDER_JOINTS, *ELBOW)]
_ARM_COLUMNS = [0, 1, 2, 6, 7]
"""Where MuJoCo's shoulder and elbow columns go in ``User.jacobian``'s (3, 8)."""


@dataclass
class User:
    """One simulated person: traits, targets (the world: the upright thorax frame), rest
    pose, arm, and the hip its trunk turns about."""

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
        self.hip = np.asarray(self.traits.hip_m, float)
        self._last_intact: tuple[bytes, FloatArray] | None = None
        self._q = np.zeros(len(JOINTS))  # the pose in MuJoCo's joint order, wrist straight
        self._q_shoulder = [JOINTS.index(j) for j in SHOULDER_JOINTS]
        self._q_elbow = [JOINTS.index(j) for j in ELBOW]
        self._rotations: dict[bytes, tuple[FloatArray, FloatArray]] = {}
        self._step_limits: tuple | None = None  # body_step's, for its last (cfg, dt)
        self.rest_tip = self.tip(*self.rest())
        self._posture = PointElbow.of(self.cohort, "P3", self.traits, self.rest_tip)

    def _set(self, shoulder: FloatArray, elbow: FloatArray) -> None:
        q = self._q
        q[self._q_shoulder] = shoulder
        q[self._q_elbow] = elbow
        np.deg2rad(q, out=self.data.qpos)
        mujoco.mj_kinematics(self.model, self.data)

    def _trunk(self, trunk: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``trunk_axes`` of these angles, kept for the few trunks a frame of the user's
        chains turns points with (read-only arrays)."""
        key = np.asarray(trunk, float).tobytes()
        found = self._rotations.get(key)
        if found is None:
            if len(self._rotations) >= 64:
                self._rotations.clear()
            found = trunk_axes(trunk)
            for a in found:
                a.flags.writeable = False
            self._rotations[key] = found
        return found

    def to_world(self, point: FloatArray, trunk: FloatArray) -> FloatArray:
        """A point of the thorax frame in the world, the trunk at ``trunk`` (deg)."""
        return self.hip + self._trunk(trunk)[0] @ (np.asarray(point, float) - self.hip)

    def to_thorax(self, point: FloatArray, trunk: FloatArray) -> FloatArray:
        """A world point in the thorax frame, the trunk at ``trunk`` (deg)."""
        return self.hip + self._trunk(trunk)[0].T @ (np.asarray(point, float) - self.hip)

    def tip(
        self, shoulder: FloatArray, elbow: FloatArray, trunk: FloatArray = UPRIGHT
    ) -> FloatArray:
        """Fingertip (3,), world frame (the upright thorax frame), m."""
        self._set(shoulder, elbow)
        return self.to_world(self.data.site_xpos[self.site], trunk)

    def shoulder_centre(self, trunk: FloatArray) -> FloatArray:
        """The glenohumeral centre in the world, m."""
        return self.to_world(np.asarray(self.traits.segments.shoulder, float), trunk)

    def goal_cm(self, point: FloatArray, trunk: FloatArray) -> FloatArray:
        """A world point as a goal model's input (``goal.GOAL_COLUMNS``): relative to the
        shoulder centre in the thorax frame, the trunk at ``trunk``, cm."""
        shoulder = np.asarray(self.traits.segments.shoulder, float)
        return (self.to_thorax(point, trunk) - shoulder) * 100.0

    def jacobian(self, shoulder: FloatArray, elbow: FloatArray, trunk: FloatArray) -> FloatArray:
        """d fingertip (world) / d (sh_x, sh_y, sh_z, tr_flex, tr_bend, tr_rot, el_x, el_y),
        m/rad (3, 8): MuJoCo's arm columns turned with the trunk, and the trunk's exact:
        each trunk axis (``trunk_axes``) crossed with the fingertip about the hip."""
        self._set(shoulder, elbow)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_jacSite(self.model, self.data, self._jac, None, self.site)
        rotation, axes = self._trunk(trunk)
        out = np.empty((3, 8))
        out[:, _ARM_COLUMNS] = rotation @ self._jac[:, _MUJOCO_COLUMNS]
        x, y, z = (rotation @ (self.data.site_xpos[self.site] - self.hip)).tolist()
        out[:, 3:6] = np.array([[0.0, z, -y], [-z, 0.0, x], [y, -x, 0.0]]) @ axes  # axis x p
        return out

    def rest(self) -> tuple[FloatArray, FloatArray]:
        """Rest shoulder (sh_x, sh_y, sh_z) and elbow (el_x, el_y), deg."""
        r = self.rest_angles
        return np.array([r[j] for j in SHOULDER_JOINTS]), np.array([r["el_x"], r["el_y"]])

    def intact_elbow(self, tip: FloatArray, trunk: FloatArray = UPRIGHT) -> FloatArray:
        """The elbow the user's own arm would have with the fingertip at ``tip`` (world),
        the trunk at ``trunk``: the cohort's redundancy resolution (preferred swivel,
        palm-down pronation share) of that point in the thorax frame. The last answer is
        kept: a frame that asks twice for the same point (the oracle's command and the
        user's intention) pays once; the point's own call (``cohort.point.PointElbow``,
        ``arm_posture`` on one point) is a few tens of microseconds."""
        tip = self.to_thorax(tip, trunk)
        key = tip.tobytes()
        if self._last_intact is not None and self._last_intact[0] == key:
            return self._last_intact[1].copy()
        elbow = np.array(self._posture(tip))
        self._last_intact = (key, elbow)
        return elbow.copy()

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
        self._c = np.array(
            [
                p0,
                V,
                A / 2,
                10 * d - 6 * V - 1.5 * A,
                -15 * d + 8 * V + 1.5 * A,
                6 * d - 3 * V - 0.5 * A,
            ]
        )  # (6, 3): the coefficients of tau^0 ... tau^5

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Planned position, velocity and acceleration at ``t`` (at rest at the goal after
        the plan's end)."""
        tau = (t - self.t0) / self.T
        if tau >= 1.0:
            zero = np.zeros_like(self.goal)
            return self.goal.copy(), zero, zero.copy()
        t1 = max(tau, 0.0)
        t2 = t1 * t1
        t3 = t2 * t1
        t4 = t3 * t1
        # the powers of tau and their derivatives, one product with the coefficients
        basis = np.array(
            [
                [1.0, t1, t2, t3, t4, t4 * t1],
                [0.0, 1.0, 2 * t1, 3 * t2, 4 * t3, 5 * t4],
                [0.0, 0.0, 2.0, 6 * t1, 12 * t2, 20 * t3],
            ]
        )
        pos, vel, acc = basis @ self._c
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


NORMALISER_DEG2 = 1.0
"""Regulariser of the internal model's input scaling, deg^2 (a body 1 deg from rest)."""
POWER_FRAMES = 120
"""Frames over which the internal model averages its inputs' power (1 s)."""


class ElbowModel:
    """The user's internal model of a prosthetic elbow: how its change follows the user's
    own intention and movement, ``d elbow = A d intended + G d shoulder`` (deg), where
    ``intended`` is the elbow the user's own arm would have for the plan (the motor
    intention an amputee keeps for the lost joint) and ``shoulder`` its residual limb's
    angles. Learned from what the user sees: it starts naive (``A = G = 0``: an elbow
    believed fixed, today's prosthesis users' first assumption) and is updated every frame by
    the normalised least-mean-squares delta rule (Widrow & Hoff 1960), the error-based
    learning of internal models (Wolpert, Ghahramani & Jordan 1995; trial by trial,
    Thoroughman & Shadmehr 2000): how far the elbow is seen (delayed) to have moved since
    the movement began, against the prediction from how far the intention and the shoulder
    had moved by that remembered moment. The user moves
    with it (the elbow it expects from its intention is left out of what the body must do,
    and the shoulder's Jacobian includes the elbow it expects to follow the shoulder) and
    sees through it (the elbow now estimated from the delayed view plus the change expected
    since, a Smith predictor: Miall et al. 1993). It lives across episodes: the user learns
    over repeated reaches. An oracle elbow teaches ``A`` near 1 and ``G`` near 0, a locked
    one ``A = G = 0``, a shoulder-driven model its own coupling."""

    def __init__(self, rate: float) -> None:
        self.rate = rate
        self.M = np.zeros((2, 5))  # [A | G]
        self.power = np.zeros(5)  # running mean square of each input, deg^2

    @property
    def A(self) -> FloatArray:  # noqa: N802 (the model's name)
        """Elbow change per change of the intended elbow (2 x 2)."""
        return self.M[:, :2]

    @property
    def G(self) -> FloatArray:  # noqa: N802 (the model's name)
        """Elbow change per change of the shoulder (2 x 3, deg/deg)."""
        return self.M[:, 2:]

    def predict(self, d_intended: FloatArray, d_shoulder: FloatArray) -> FloatArray:
        """The elbow change expected from changes of the intention and the shoulder (deg)."""
        return self.M @ np.concatenate([d_intended, d_shoulder])

    def learn(self, d_intended: FloatArray, d_shoulder: FloatArray, d_seen: FloatArray) -> None:
        """One normalised LMS step from a remembered moment: how far the intention and the
        shoulder had moved from rest then, and how far the elbow is seen to have moved.
        Each input is scaled by its running RMS first (a diagonal preconditioner), so a
        small but steady flexion is learned as fast as a large shoulder movement."""
        x = np.concatenate([d_intended, d_shoulder])
        self.power += (x * x - self.power) / POWER_FRAMES
        scale = np.sqrt(self.power + NORMALISER_DEG2)
        z = x / scale
        error = d_seen - self.M @ x
        self.M += self.rate * (error[:, None] * (z / scale)) / (float(z @ z) + 1.0)


def solve3(m: FloatArray, b: FloatArray) -> FloatArray:
    """``np.linalg.solve`` of one 3 x 3 system by its adjugate, in floats (a damped,
    well-conditioned system; a few times faster than LAPACK's call on this size)."""
    (a, b1, c), (d, e, f), (g, h, i) = m.tolist()
    x, y, z = b.tolist()
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c0 + b1 * c1 + c * c2
    return np.array(
        [
            (c0 * x + (c * h - b1 * i) * y + (b1 * f - c * e) * z) / det,
            (c1 * x + (a * i - c * g) * y + (c * d - a * f) * z) / det,
            (c2 * x + (b1 * g - a * h) * y + (a * e - b1 * d) * z) / det,
        ]
    )


_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


def body_step(
    user: User,
    shoulder: FloatArray,
    trunk: FloatArray,
    elbow_seen: FloatArray,
    velocity: FloatArray,
    *,
    cfg: ControlConfig,
    weights: FloatArray,
    dt: float,
    rng: np.random.Generator,
    elbow_rate: FloatArray | None = None,
    coupling: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The next shoulder and trunk angles (deg) for the fingertip ``velocity``, at the body
    as the user believes it is (its shoulder and trunk now, the elbow as seen).

    The arm first, the trunk for what it leaves (task priority, Nakamura et al. 1987;
    trunk recruitment in reaching is compensatory, Levin 2002): the shoulder step is damped
    least squares on the shoulder's columns of the fingertip Jacobian; the trunk takes the
    velocity the shoulder cannot give (the distance to the shoulder, which only the elbow
    or the trunk changes), by least squares weighted by each trunk DOF's effort; where the
    task leaves the trunk free it is drawn back upright (the trunk step's null space). Speed
    and range limited, with signal-dependent motor noise (six draws a frame, trunk or not,
    so that every condition shares them).

    What the user expects of the elbow enters the step: ``elbow_rate`` (deg per frame), an
    elbow movement it makes itself (its own arm), is left out of what the body must do;
    ``coupling`` (``ElbowModel.G``), an elbow it expects to follow its shoulder, is part of
    the shoulder's Jacobian, ``J_sh + J_el G``."""
    J = user.jacobian(shoulder, elbow_seen, trunk)
    J_el = J[:, 6:]
    v = velocity * dt
    if elbow_rate is not None:
        v = v - J_el @ np.deg2rad(elbow_rate)
    J_sh = J[:, :3] if coupling is None else J[:, :3] + J_el @ coupling
    arm = J_sh.T @ solve3(J_sh @ J_sh.T + cfg.damping_m**2 * _EYE3, v)
    step = np.zeros(6)
    step[:3] = arm
    if cfg.trunk:
        # the lean for the residual, and the upright pull in its null space: one system,
        # W^-1 J^T M^-1 (residual - J upright) + upright (M = J W^-1 J^T + damping^2 I)
        J_tr = J[:, 3:6]
        jw = J_tr * (1.0 / weights[3:])
        residual = v - J_sh @ arm
        upright = -np.deg2rad(trunk) * cfg.posture_per_s * dt
        m = jw @ J_tr.T + cfg.damping_m**2 * _EYE3
        step[3:] = jw.T @ solve3(m, residual - J_tr @ upright) + upright
    step = np.rad2deg(step)
    lo, hi, speed = _limits(user, cfg, dt)
    step = np.minimum(np.maximum(step, -speed), speed)
    step = step + cfg.motor_noise * np.abs(step) * rng.standard_normal(6)
    new_shoulder = np.minimum(np.maximum(shoulder + step[:3], lo[:3]), hi[:3])
    if not cfg.trunk:
        return new_shoulder, trunk.copy()
    new_trunk = np.minimum(np.maximum(trunk + step[3:], lo[3:]), hi[3:])
    return new_shoulder, new_trunk


def _limits(user: User, cfg: ControlConfig, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The range (lo, hi) of the shoulder's and the trunk's angles and their largest step
    in a frame, deg (6,) each: kept on the user for the last (cfg, dt) asked."""
    kept = user._step_limits
    if kept is not None and kept[0] is cfg and kept[1] == dt:
        return kept[2]
    ranges = [user.range_deg[j] for j in SHOULDER_JOINTS]
    ranges += [cfg.trunk_range_deg[j] for j in TRUNK_JOINTS]
    lo, hi = (np.array([float(r[k]) for r in ranges]) for k in (0, 1))
    speed = np.array([cfg.max_speed_deg_s] * 3 + [cfg.trunk_max_speed_deg_s] * 3) * dt
    user._step_limits = (cfg, dt, (lo, hi, speed))
    return lo, hi, speed
