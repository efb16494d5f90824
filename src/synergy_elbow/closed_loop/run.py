"""Every condition of the closed loop on one subject: intact, oracle, locked, each export."""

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

log = logging.getLogger(__name__)
EPISODE_KEYS = ["condition", "subject", "target", "repetition"]


def episode_noise(seed: int, subject: str, target: int, repetition: int) -> Noise:
    """The same noise for every condition of one (subject, target, repetition), one stream
    per source (motor, timing, sensor): the conditions differ only in the elbow, and a
    condition that draws more of one kind (a predictor's sensor noise) leaves the others
    as they are."""
    key = zlib.crc32(f"{seed}/closed_loop/{subject}/{target}/{repetition}".encode())
    motor, timing, sensor = (np.random.default_rng(s) for s in np.random.SeedSequence(key).spawn(3))
    return Noise(motor=motor, timing=timing, sensor=sensor)


def sources(user: User, exports: Mapping[str, tuple], *, live_cfg, control, task, tau_s):
    """``{condition: elbow source}``: intact, oracle, locked and one live prosthesis per
    export (``exports``: name -> (module, meta)), under ``live_cfg`` or (None) each export's
    own stored live rules, as the service would apply them."""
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
        predictor = LivePredictor(module, meta, rules, control.sensor_noise_deg)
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
) -> dict[str, pd.DataFrame]:
    """Episodes (one row per condition x target x repetition) and their frames."""
    rows, frames = [], []
    prostheses = [c for c in (*BASELINES, *exports) if c != "intact"]
    learned = {c: ElbowModel(control.learning_rate) for c in prostheses}
    for repetition in range(1, repetitions + 1):
        for target in sorted(user.targets):
            for condition in [*BASELINES, *exports]:
                noise = episode_noise(seed, subject, target, repetition)
                source = sources(
                    user,
                    {condition: exports[condition]} if condition in exports else {},
                    live_cfg=live_cfg,
                    control=control,
                    task=task,
                    tau_s=tau_s,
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
