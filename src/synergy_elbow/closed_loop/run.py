"""Every condition of the closed loop on one subject: intact, oracle, locked, compensation,
each export, and each goal export under each goal error (``<export>@<error>``)."""

import logging
import zlib
from collections.abc import Mapping

import numpy as np
import pandas as pd

from synergy_elbow.closed_loop.sim import (
    BASELINES,
    CompensationElbow,
    IntactElbow,
    LiveElbow,
    LivePredictor,
    LockedElbow,
    Noise,
    OracleElbow,
    run_episode,
)
from synergy_elbow.closed_loop.slices import ClosedLoopStudy3Slice, ControlConfig, TaskConfig
from synergy_elbow.closed_loop.user import ElbowModel, User
from synergy_elbow.goal import VisionGoal
from synergy_elbow.realtime.predictor import goal_indices

log = logging.getLogger(__name__)


def episode_noise(seed: int, subject: str, target: int, repetition: int) -> Noise:
    """The same noise for every condition of one (subject, target, repetition), one stream
    per source (motor, timing, sensor): the conditions differ only in the elbow, and a
    condition that draws more of one kind (a predictor's sensor noise) leaves the others
    as they are."""
    key = zlib.crc32(f"{seed}/closed_loop/{subject}/{target}/{repetition}".encode())
    streams = np.random.SeedSequence(key).spawn(4)
    motor, timing, sensor, goal = (np.random.default_rng(s) for s in streams)
    return Noise(motor=motor, timing=timing, sensor=sensor, goal=goal)


def conditions(
    exports: Mapping[str, tuple], goal_errors: Mapping[str, object]
) -> dict[str, tuple[str, VisionGoal | None]]:
    """``{condition: (export, how its goal is located)}``: every export, and every goal
    model's also as ``<export>@<error>`` under each of ``goal_errors`` (name -> an object
    with ``sd_cm`` and ``wrong_share``, ``study3.closed_loop.goal_errors``)."""
    out: dict[str, tuple[str, VisionGoal | None]] = {}
    for name, (_, meta) in exports.items():
        goal = bool(goal_indices(meta["columns"]))
        out[name] = (name, VisionGoal() if goal else None)
        for error, spec in goal_errors.items() if goal else ():
            vision = VisionGoal(sd_cm=float(spec.sd_cm), wrong_share=float(spec.wrong_share))
            out[f"{name}@{error}"] = (name, vision)
    return out


def sources(
    user: User,
    exports: Mapping[str, tuple],
    *,
    live_cfg,
    control,
    task,
    tau_s,
    vision: Mapping[str, VisionGoal | None] | None = None,
):
    """``{condition: elbow source}``: intact, oracle, locked and one live prosthesis per
    export (``exports``: condition -> (module, meta); ``vision``: how a goal model's
    goal is located, exact where not given), under ``live_cfg`` or (None) each export's own
    stored live rules, as the service would apply them."""
    from synergy_elbow.realtime.live import live_config

    out = {
        "intact": IntactElbow(user),
        "oracle": OracleElbow(user, tau_s=tau_s),
        "locked": LockedElbow(),
        "compensation": CompensationElbow(
            user,
            tau_s=tau_s,
            gain_per_s=control.compensation_gain_per_s,
            damping_m=control.damping_m,
        ),
    }
    for name, (module, meta) in exports.items():
        rules = live_cfg or live_config(meta)
        seen = (vision or {}).get(name)
        predictor = LivePredictor(module, meta, rules, control.sensor_noise_deg, seen)
        out[name] = LiveElbow(predictor, tau_s=tau_s, warmup_s=task.warmup_s)
    return out


def run_subject(
    user: User,
    subject: str,
    exports: Mapping[str, tuple],
    *,
    live_cfg,
    control: ControlConfig,
    task: TaskConfig,
    tau_s: float,
    repetitions: int,
    seed: int,
    goal_errors: Mapping[str, object] | None = None,
) -> dict[str, pd.DataFrame]:
    """Episodes (one row per condition x target x repetition) and their frames; the
    conditions: ``BASELINES``, then ``conditions(exports, goal_errors)``."""
    rows, frames = [], []
    models = conditions(exports, goal_errors or {})
    prostheses = [c for c in (*BASELINES, *models) if c != "intact"]
    learned = {c: ElbowModel(control.learning_rate) for c in prostheses}
    for repetition in range(1, repetitions + 1):
        for target in sorted(user.targets):
            for condition in [*BASELINES, *models]:
                noise = episode_noise(seed, subject, target, repetition)
                export, vision = models.get(condition, (None, None))
                source = sources(
                    user,
                    {condition: exports[export]} if export is not None else {},
                    live_cfg=live_cfg,
                    control=control,
                    task=task,
                    tau_s=tau_s,
                    vision={condition: vision},
                )[condition]
                source.internal = learned.get(condition)  # kept across the user's reaches
                found, path = run_episode(
                    user, source, target, control=control, task=task, noise=noise
                )
                keys = {
                    "condition": condition,
                    "subject": subject,
                    "target": target,
                    "repetition": repetition,
                    "block": repetition,  # a block: every target once, the user learning on
                }
                rows.append({**keys, **found})
                frames.append(path.assign(**keys))
        log.info("%s: repetition %d of %d done", subject, repetition, repetitions)
    episodes = pd.DataFrame(rows)
    intact = episodes[episodes["condition"] == "intact"].set_index(["target", "repetition"])
    idx = pd.MultiIndex.from_frame(episodes[["target", "repetition"]])
    for part in ("shoulder", "trunk"):  # compensation: beyond the intact user's own
        ref = intact[f"{part}_range_deg"].reindex(idx).to_numpy()
        episodes[f"{part}_excursion_deg"] = episodes[f"{part}_range_deg"].to_numpy() - ref
    return {"episodes": episodes, "frames": pd.concat(frames, ignore_index=True)}


def configs(cfg: ClosedLoopStudy3Slice) -> tuple[ControlConfig, TaskConfig, float]:
    """The motor-control model, the task and the actuator lag from ``study3.closed_loop``
    (and the touch radius): each field read from the slice by name, so a key missing there
    fails here instead of falling back to a second default."""
    c = cfg.closed_loop.model_dump()
    control = ControlConfig.model_validate({k: c[k] for k in ControlConfig.model_fields})
    task_keys = [k for k in TaskConfig.model_fields if k != "radius_m"]
    task = TaskConfig.model_validate({"radius_m": cfg.radius_m, **{k: c[k] for k in task_keys}})
    return control, task, float(c["actuator_tau_s"])
