"""One closed-loop episode: from rest to a target and back, the elbow from its source.

Sources of the elbow (``condition``): ``intact`` (the user's own arm: the cohort's
redundancy resolution of the planned fingertip, felt without delay), ``oracle`` (that same
elbow as a prosthesis's command, on the models' path: seen with the visual delay, through
the actuator lag), ``locked`` (fixed at the rest angle, a passive prosthesis), and a
prosthesis driven live by a predictor: every 1/120 s the streamed shoulder (and head)
angles go through the service's ``FrameHandler`` (causal filter, 10-frame window, bad-frame
rules, range-of-motion clamp) and the answer through the same first-order actuator lag. The
user sees a prosthesis only through the visual delay.

A goal model's stream also carries the movement goal: the target as a vision system
locates it (``goal.VisionGoal``: exact, or with a position error or a wrong target, drawn
once per reach), relative to the shoulder in the thorax frame as the trunk moves.

Every source of noise has its own random stream (:class:`Noise`): the motor noise of the
shoulder steps, the reach durations, the sensor noise on the streamed angles and the goal's
errors, so every condition of one episode shares the user's noise draw for draw.
"""

import math
from collections import deque
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from synergy_elbow.angles import ELBOW
from synergy_elbow.closed_loop.slices import ControlConfig, TaskConfig
from synergy_elbow.closed_loop.user import (
    SHOULDER_JOINTS,
    TRUNK_JOINTS,
    UPRIGHT,
    ElbowModel,
    FloatArray,
    Planner,
    User,
    body_step,
    effort_weights,
    min_jerk,
    solve3,
)
from synergy_elbow.goal import GOAL_COLUMNS, VisionGoal
from synergy_elbow.realtime.live import LiveRules
from synergy_elbow.realtime.predictor import FrameHandler, Predictor, goal_indices, lockstep
from synergy_elbow.realtime.protocol import Frame

FS_HZ = 120.0
ORACLE_MIN_PCT = 99.0
"""The oracle must touch this share of the targets before any model is judged."""


class Noise(NamedTuple):
    """One episode's random streams, one per source of noise (``run.episode_noise``)."""

    motor: np.random.Generator
    """Signal-dependent motor noise of the shoulder steps (three draws a frame)."""
    timing: np.random.Generator
    """The reach and return durations (one draw each)."""
    sensor: np.random.Generator
    """White noise on the angles a predictor is streamed (one draw per angle a frame)."""
    goal: np.random.Generator
    """The goal's errors as a vision system makes them (``goal.VisionGoal``, once a reach)."""


class Elbow:
    """An elbow source: ``reset`` at rest, then ``step`` once per frame."""

    proprioceptive = False
    """True: the user feels this elbow (no visual delay)."""
    internal: ElbowModel | None = None
    """The user's internal model of this elbow (a prosthesis), kept across episodes by the
    caller; None: the user believes it fixed and learns nothing."""

    def reset(
        self, shoulder: FloatArray, head: FloatArray, elbow: FloatArray, noise: Noise
    ) -> None:
        """At rest before the target appears (``noise``: the episode's streams)."""
        self.elbow = np.asarray(elbow, float).copy()

    def aim(self, user: User, target: int, rng: np.random.Generator) -> None:
        """The episode's target, before ``reset`` (a goal model is streamed where it is)."""

    def step(
        self, shoulder: FloatArray, head: FloatArray, planned: FloatArray, trunk: FloatArray
    ) -> FloatArray:
        """The elbow this frame, from the body's angles now and the plan (thorax frame)."""
        raise NotImplementedError

    def steps(
        self, shoulder: FloatArray, head: FloatArray, planned: FloatArray, trunk: FloatArray
    ) -> Generator[Predictor, Any, FloatArray]:
        """:meth:`step` as a generator that yields the predictor whose forward pass the
        frame needs (``realtime.predictor.lockstep`` answers it); this one needs none."""
        yield from ()
        return self.step(shoulder, head, planned, trunk)


class IntactElbow(Elbow):
    """The user's own elbow: where the cohort's posture puts it for the planned fingertip."""

    proprioceptive = True

    def __init__(self, user: User) -> None:
        self.user = user

    def step(self, shoulder, head, planned, trunk):
        self.elbow = self.user.intact_elbow(planned)
        return self.elbow


class LockedElbow(Elbow):
    """A passive prosthesis locked at the rest angle."""

    def step(self, shoulder, head, planned, trunk):
        return self.elbow


class ProsthesisElbow(Elbow):
    """A powered elbow: ``command(shoulder, head, planned)`` per frame, then a first-order
    lag of time constant ``tau_s`` (0: none)."""

    def __init__(self, command: Callable, *, tau_s: float) -> None:
        self.command = command
        self.alpha = 1.0 if tau_s <= 0 else 1.0 - math.exp(-1.0 / (FS_HZ * tau_s))

    def step(self, shoulder, head, planned, trunk):
        return self.follow(self.command(shoulder, head, planned, trunk))

    def follow(self, target) -> FloatArray:
        """The motor one frame on towards ``target`` (None: no new command)."""
        if target is not None:
            self.elbow = self.elbow + self.alpha * (np.asarray(target, float) - self.elbow)
        return self.elbow


class OracleElbow(ProsthesisElbow):
    """A perfect predictor: the elbow the user's own arm would have now (the intact
    condition's, for the planned fingertip) as the prosthesis's command, on exactly the
    models' path: the same frame timing (the command of a frame from that frame's state),
    the actuator lag, and seen only through the visual delay. The gap from it to a model
    is that model's own cost."""

    def __init__(self, user: User, *, tau_s: float) -> None:
        super().__init__(
            lambda shoulder, head, planned, trunk: user.intact_elbow(planned), tau_s=tau_s
        )


class CompensationElbow(ProsthesisElbow):
    """No model: the elbow moves so as to cancel the body's compensation (Legrand et al.
    2021, IEEE T-MRB): each frame it measures (a trunk sensor) the fingertip displacement the
    trunk's lean makes and commands the elbow velocity that makes that displacement itself,
    ``gain_per_s`` of it a second, by damped least squares on the elbow's Jacobian; the
    motor follows the commanded velocity through the actuator lag. As the elbow takes the
    displacement over, the user's posture brings the trunk back upright, so the loop rests
    at the target reached without trunk compensation. Only the trunk's compensation is used
    (its upright posture is a defined reference; Legrand et al. use the shoulder's too)."""

    def __init__(self, user: User, *, tau_s: float, gain_per_s: float, damping_m: float) -> None:
        super().__init__(lambda *_: None, tau_s=tau_s)
        self.user, self.gain, self.damping = user, gain_per_s, damping_m

    def reset(self, shoulder, head, elbow, noise) -> None:
        super().reset(shoulder, head, elbow, noise)
        self.velocity = np.zeros(2)

    def step(self, shoulder, head, planned, trunk):
        user = self.user
        lean = user.tip(shoulder, self.elbow, trunk) - user.tip(shoulder, self.elbow, UPRIGHT)
        J = user.jacobian(shoulder, self.elbow, trunk)[:, 6:]
        wanted = J.T @ solve3(J @ J.T + self.damping**2 * np.eye(3), lean)
        command = np.rad2deg(wanted) * self.gain  # deg/s
        self.velocity = self.velocity + self.alpha * (command - self.velocity)
        self.elbow = self.elbow + self.velocity / FS_HZ
        return self.elbow


class LivePredictor:
    """The service's predictor on a simulated stream: the user's angles (plus the IMU's
    noise) in the model's column order, one frame per call."""

    def __init__(
        self, module, meta, cfg: LiveRules, noise_deg: float, vision: VisionGoal | None = None
    ):
        self.columns = list(meta["columns"])
        members = int(meta.get("members", 1))
        goal = goal_indices(self.columns)
        predictor = Predictor(
            module,
            n_inputs=len(self.columns),
            window=int(meta["window"]),
            members=members,
            goal=goal,
        )
        self.handler = FrameHandler(predictor, cfg, outputs=tuple(meta.get("outputs", ELBOW)))
        self.noise = noise_deg
        self.angles = [i for i in range(len(self.columns)) if i not in goal]
        streamed = [*SHOULDER_JOINTS, "hd_x", "hd_y", "hd_z", *GOAL_COLUMNS]
        unknown = sorted(set(self.columns) - set(streamed))
        if unknown:
            raise ValueError(f"closed loop: the user streams no {unknown} (only {streamed})")
        self._order = [streamed.index(c) for c in self.columns]
        """Each column's place in (shoulder, head, goal) as ``_frame`` joins them."""
        self.vision = vision if goal else None
        """How the goal is located (a goal model: exact by default); None: no goal."""
        if goal and self.vision is None:
            self.vision = VisionGoal()
        self.user: User | None = None
        self.point: FloatArray | None = None
        """The goal as located, a world point (m)."""
        self.rng: np.random.Generator | None = None
        self.seq = 0

    def aim(self, user: User, target: int, rng: np.random.Generator) -> None:
        """Locate the episode's target (the vision's error drawn from ``rng``)."""
        if self.vision is None:
            return
        goals = {k: user.goal_cm(p, UPRIGHT) for k, p in user.targets.items()}
        seen = self.vision.perceive(target, goals, rng)
        self.user = user
        self.point = user.to_world(user.traits.segments.shoulder + seen / 100.0, UPRIGHT)

    def reset(self, rng: np.random.Generator) -> None:
        """A new stream whose sensor noise comes from ``rng`` (the episode's sensor stream)."""
        self.handler.reset()
        self.rng, self.seq = rng, 0

    def __call__(self, shoulder, head, planned, trunk=UPRIGHT, *, answer: bool = True):
        """The live answer to this frame (None before the first); ``answer`` False: the
        frame goes through the filter, the window and the frame rules, but the network is
        not run (its answer would not be used: the warm-up at rest, whose last frame's
        answer alone sets the elbow), so the state is the same and the answers after it
        are exact."""
        frame = self._frame(shoulder, head, trunk)
        predictor = self.handler.predictor
        module, predictor.module = predictor.module, predictor.module if answer else None
        try:
            d = self.handler.frame(frame)
        finally:
            predictor.module = module
        return d.output if answer else None

    def steps(self, shoulder, head, planned, trunk=UPRIGHT) -> Generator[Predictor, Any, Any]:
        """:meth:`__call__` as a generator that yields the predictor for its forward pass
        (``realtime.predictor.lockstep``)."""
        d = yield from self.handler.steps(self._frame(shoulder, head, trunk))
        return d.output

    def _frame(self, shoulder, head, trunk) -> Frame:
        """This frame's datagram: the angles (plus the IMU's noise) and the goal, in the
        model's column order."""
        parts = [np.asarray(shoulder, float), np.asarray(head, float)]
        assert self.rng is not None, "reset(rng) before the first frame"
        if self.vision is not None:
            assert self.user is not None and self.point is not None, "aim() before reset()"
            parts.append(self.user.goal_cm(self.point, trunk))
        values = np.concatenate(parts)[self._order]
        values[self.angles] += self.noise * self.rng.standard_normal(len(self.angles))
        frame = Frame(self.seq, self.seq / FS_HZ, tuple(values.tolist()))
        self.seq += 1
        return frame


class LiveElbow(ProsthesisElbow):
    """A prosthesis driven by an exported model through the live path."""

    def __init__(self, predictor: LivePredictor, *, tau_s: float, warmup_s: float) -> None:
        super().__init__(predictor, tau_s=tau_s)
        self.predictor, self.warmup = predictor, int(round(warmup_s * FS_HZ))

    def aim(self, user, target, rng):
        self.predictor.aim(user, target, rng)

    def steps(self, shoulder, head, planned, trunk):
        return self.follow((yield from self.predictor.steps(shoulder, head, planned, trunk)))

    def reset(self, shoulder, head, elbow, noise):
        super().reset(shoulder, head, elbow, noise)
        self.predictor.reset(noise.sensor)
        out = None
        for k in range(self.warmup):  # the stream runs at rest before the target appears
            out = self.predictor(shoulder, head, None, answer=k == self.warmup - 1)
        if out is not None:
            self.elbow = np.asarray(out, float).copy()


def _head_at(user: User, t: float, start: FloatArray, goal: FloatArray) -> FloatArray:
    lead, dur = user.traits.gaze_lead_s, user.traits.head_duration_s
    return start + min_jerk((t + lead) / dur) * (goal - start)


@dataclass
class Body:
    """The simulated body in one frame: shoulder and trunk angles, the elbow, deg."""

    shoulder: FloatArray
    trunk: FloatArray
    elbow: FloatArray


def _phase(user, source, planner, body, head0, head1, *, control, noise, until, stop):
    """Simulate frames until ``stop(t, tip)`` or ``until(t)`` of a frame at time ``t``;
    returns the recorded rows (``COLUMNS``, one array a frame; that frame the last) and the
    final body.

    The user feels its shoulder and trunk now and its own elbow now (``proprioceptive``);
    a prosthesis it sees ``feedback_delay_s`` late, and with an internal model
    (``source.internal``) it estimates the elbow now from that view and the elbow change
    its shoulder movement since should have caused, and learns from the view."""
    dt = 1.0 / FS_HZ
    delay = int(round(control.feedback_delay_s / dt))
    # histories from d + 1 frames ago ([0]) to now ([-1]); [1] is what the user sees now
    elbows = deque([body.elbow.copy()] * (delay + 2), maxlen=delay + 2)
    shoulders = deque([body.shoulder.copy()] * (delay + 2), maxlen=delay + 2)
    intended = deque([body.elbow.copy()] * (delay + 2), maxlen=delay + 2)
    weights = effort_weights(user.traits, trunk_effort=control.trunk_effort)
    model = None if source.proprioceptive else source.internal
    rest = (intended[0].copy(), shoulders[0].copy(), elbows[0].copy())  # the phase's start
    shoulder, trunk, elbow = body.shoulder, body.trunk, body.elbow
    rows, t, last_plan = [], 0.0, 0.0
    while True:
        rate, coupling = None, None
        if source.proprioceptive:
            elbow_seen, rate = elbow, elbows[-1] - elbows[-2]  # felt, and its own command
        elif model is None:
            elbow_seen = elbows[1]
        else:
            # what the user sees now against its intention and shoulder then, from rest
            model.learn(intended[1] - rest[0], shoulders[1] - rest[1], elbows[1] - rest[2])
            elbow_seen = elbows[1] + model.predict(
                intended[-1] - intended[1], shoulder - shoulders[1]
            )
            rate = model.A @ (intended[-1] - intended[-2])  # its intention, as it expects it
            coupling = model.G
        estimate = user.tip(shoulder, elbow_seen, trunk)
        if t - last_plan >= control.replan_s - 1e-9 and t > 0:
            planner.replan(estimate, t, min_s=control.min_correction_s)
            last_plan = t
        planned, velocity = planner.at(t, dt)
        command = velocity + control.gain_per_s * (planned - estimate)
        shoulder, trunk = body_step(
            user,
            shoulder,
            trunk,
            elbow_seen,
            command,
            cfg=control,
            weights=weights,
            dt=dt,
            rng=noise.motor,
            elbow_rate=rate,
            coupling=coupling,
        )
        head = _head_at(user, t, head0, head1)
        planned_thorax = user.to_thorax(planned, trunk)  # what the arm itself must do
        elbow = np.asarray((yield from source.steps(shoulder, head, planned_thorax, trunk)), float)
        elbow = elbow.copy()
        elbows.append(elbow)
        shoulders.append(shoulder.copy())
        if model is not None:
            intended.append(user.intact_elbow(planned_thorax))
        tip = user.tip(shoulder, elbow, trunk)
        base = user.shoulder_centre(trunk)
        rows.append(np.concatenate(([t], shoulder, elbow, head, trunk, tip, planned, base)))
        if stop(t, tip) or until(t):
            return rows, Body(shoulder, trunk, elbow)
        t += dt


def _last_before(t: float, limit_s: float) -> bool:
    """Whether a frame at ``t`` is the last one before ``limit_s`` (frames at k / 120 s)."""
    return t + 1.0 / FS_HZ >= limit_s - 1e-9


COLUMNS = [
    "t_s",
    *SHOULDER_JOINTS,
    *ELBOW,
    "hd_x",
    "hd_y",
    "hd_z",
    *TRUNK_JOINTS,
    "x_m",
    "y_m",
    "z_m",
    "plan_x_m",
    "plan_y_m",
    "plan_z_m",
    "shoulder_x_m",
    "shoulder_y_m",
    "shoulder_z_m",
]


def run_episode(
    user: User,
    source: Elbow,
    target: int,
    *,
    control: ControlConfig,
    task: TaskConfig,
    noise: Noise,
) -> tuple[dict, pd.DataFrame]:
    """Rest -> target -> rest; the episode's measures and its frames (``phase`` reach or
    return): :func:`episode_steps` on its own."""
    steps = episode_steps(user, source, target, control=control, task=task, noise=noise)
    return lockstep([steps])[0]


def episode_steps(
    user: User,
    source: Elbow,
    target: int,
    *,
    control: ControlConfig,
    task: TaskConfig,
    noise: Noise,
) -> Generator[Predictor, Any, tuple[dict, pd.DataFrame]]:
    """:func:`run_episode` as a generator that yields a predictor wherever a frame needs
    its forward pass, so that ``realtime.predictor.lockstep`` can step many episodes (of
    many users) side by side with one batched pass per export and frame."""
    shoulder, elbow = user.rest()
    neutral, look = user.head(None), user.head(user.targets[target])
    source.aim(user, target, noise.goal)
    source.reset(shoulder, neutral, elbow, noise)
    body = Body(shoulder, UPRIGHT.copy(), source.elbow.copy())
    start = user.tip(body.shoulder, body.elbow, body.trunk)
    goal = user.targets[target]
    # the duration is the task's (rest to target), the same in every condition; a
    # prosthesis whose rest elbow differs starts the same plan from where its hand is
    duration = user.reach_time(float(np.linalg.norm(goal - user.rest_tip)), noise.timing)
    planner = Planner(start, goal, duration)
    touched: list[float] = []

    def touch(t, tip):
        if not touched and np.linalg.norm(tip - goal) <= task.radius_m:
            touched.append(t)
        return bool(touched) and t >= touched[0] + task.hold_s

    reach, body = yield from _phase(
        user,
        source,
        planner,
        body,
        neutral,
        look,
        control=control,
        noise=noise,
        until=lambda t: _last_before(t, task.time_limit_s),
        stop=touch,
    )
    rest_tip = user.rest_tip
    back = Planner(
        user.tip(body.shoulder, body.elbow, body.trunk),
        rest_tip,
        user.reach_time(float(np.linalg.norm(goal - rest_tip)), noise.timing),
    )
    ret, _ = yield from _phase(
        user,
        source,
        back,
        body,
        look,
        neutral,
        control=control,
        noise=noise,
        until=lambda t: _last_before(t, min(back.end_s + 0.3, task.return_limit_s)),
        stop=lambda t, tip: False,
    )
    reach, ret = np.array(reach), np.array(ret)
    frames = pd.DataFrame(np.concatenate([reach, ret]), columns=COLUMNS)
    frames["phase"] = ["reach"] * len(reach) + ["return"] * len(ret)
    found = reach_measures(reach, start, goal, touched[0] if touched else None, task=task)
    return {**found, "planned_time_s": float(planner.end_s)}, frames


def reach_measures(
    reach: FloatArray, start: FloatArray, goal: FloatArray, touched_s, *, task: TaskConfig
) -> dict:
    """Per episode, every measure over the same window, touched or not: the reach phase
    (its frames as an array, ``COLUMNS``, one row a frame), from the target's appearance to
    its end (the touch plus the hold, or the time limit); the settling test over its last
    ``settle_window_s``."""
    col = {c: k for k, c in enumerate(COLUMNS)}
    tip = reach[:, [col["x_m"], col["y_m"], col["z_m"]]]
    path = float(np.linalg.norm(np.diff(tip, axis=0), axis=1).sum()) if len(tip) > 1 else 0.0
    distance = float(np.linalg.norm(goal - start))
    t = reach[:, col["t_s"]]
    window = reach[t >= t.max() - task.settle_window_s]
    swings = max(reversals(window[:, col[c]], min_deg=task.swing_deg) for c in ELBOW)
    sh = reach[:, [col[c] for c in SHOULDER_JOINTS]]
    tr = reach[:, [col[c] for c in TRUNK_JOINTS]]
    base = reach[:, [col[c] for c in ("shoulder_x_m", "shoulder_y_m", "shoulder_z_m")]]
    return {
        "touched": touched_s is not None,
        "movement_time_s": float(touched_s) if touched_s is not None else float("nan"),
        "closest_m": float(np.linalg.norm(tip - goal, axis=1).min()),
        "path_ratio": path / distance if distance > 0 else float("nan"),
        "shoulder_range_deg": _summed_range(sh),
        "trunk_range_deg": _summed_range(tr),
        "trunk_flex_deg": float(tr[:, 0].max()),
        "trunk_bend_deg": float(np.abs(tr[:, 1]).max()),
        "trunk_rot_deg": float(np.abs(tr[:, 2]).max()),
        "shoulder_displacement_cm": float(np.linalg.norm(base - base[0], axis=1).max() * 100),
        "elbow_reversals": int(swings),
        "settled": bool(swings < 2),
    }


def _summed_range(angles: FloatArray) -> float:
    """Summed range (max - min) of each column, deg."""
    return float((angles.max(axis=0) - angles.min(axis=0)).sum()) if len(angles) else 0.0


def reversals(values: FloatArray, *, min_deg: float) -> int:
    """Direction reversals of a signal that swing back by more than ``min_deg`` (a
    turning-point counter with hysteresis): 0 or 1 for a reach that stops, 2 or more for a
    back-and-forth oscillation."""
    count, direction = 0, 0
    start = extreme = float(values[0]) if len(values) else 0.0
    for v in map(float, values[1:]):
        if direction == 0:
            if abs(v - start) > min_deg:
                direction, extreme = (1 if v > start else -1), v
        elif direction * (v - extreme) > 0:
            extreme = v
        elif abs(v - extreme) > min_deg:
            count, direction, extreme = count + 1, -direction, v
    return count
