"""The closed-loop virtual amputee: bounds, the oracle, geometry, determinism."""

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from synergy_elbow.closed_loop.figures import conditions_table
from synergy_elbow.closed_loop.run import configs, episode_rng, run_subject
from synergy_elbow.closed_loop.sim import (
    IntactElbow,
    LockedElbow,
    ProsthesisElbow,
    TaskConfig,
    reversals,
    run_episode,
)
from synergy_elbow.closed_loop.slices import (
    ClosedLoopStudy3Slice,
    EpisodeConfig,
    SummariseClosedLoopStudy3Slice,
)
from synergy_elbow.closed_loop.user import ControlConfig, make_user
from synergy_elbow.cohort.params import CohortConfig
from synergy_elbow.config import ClosedLoopConfig, validate_config
from synergy_elbow.models import ModelSpec, build_model
from synergy_elbow.realtime.export import export_torchscript, load_realtime
from synergy_elbow.train import realtime_extra, save_model

SEED = 20230401
TASK = TaskConfig(time_limit_s=3.0, return_limit_s=1.0)
CONTROL = ControlConfig()


@pytest.fixture(scope="module")
def user():
    return make_user(CohortConfig(), SEED, "S01")


def _episodes(user, make_source, targets=range(1, 9)):
    rows = []
    for target in targets:
        rng = episode_rng(SEED, "S01", target, 1)
        found, _ = run_episode(user, make_source(), target, control=CONTROL, task=TASK, rng=rng)
        rows.append({"target": target, **found})
    return pd.DataFrame(rows).set_index("target")


def test_fingertip_of_the_mujoco_arm_is_the_kinematics_fingertip(user):
    from synergy_elbow.kinematics import fingertip

    shoulder, elbow = user.rest()
    angles = dict(zip(("sh_x", "sh_y", "sh_z"), shoulder, strict=True))
    angles |= {"el_x": elbow[0], "el_y": elbow[1]}
    np.testing.assert_allclose(
        user.tip(shoulder, elbow), fingertip(angles, user.traits.segments), atol=1e-6
    )


def test_intact_user_reaches_every_target(user):
    intact = _episodes(user, lambda: IntactElbow(user))
    assert intact["touched"].all()
    assert (intact["movement_time_s"] < TASK.time_limit_s).all()
    assert (intact["path_ratio"] < 1.3).all()


def test_an_oracle_prosthesis_reaches_what_intact_reaches(user):
    def oracle(tau_s):
        def command(shoulder, head, planned):
            return user.intact_elbow(planned)

        src = ProsthesisElbow(command, tau_s=tau_s)
        src.proprioceptive = True
        return src

    intact = _episodes(user, lambda: IntactElbow(user))
    exact = _episodes(user, lambda: oracle(0.0))
    pd.testing.assert_frame_equal(exact, intact)
    lagged = _episodes(user, lambda: oracle(0.1))
    assert lagged["touched"].tolist() == intact["touched"].tolist()


def test_locked_elbow_fails_the_targets_it_cannot_reach(user):
    shoulder, elbow = user.rest()
    s = np.asarray(user.traits.segments.shoulder)
    radius = np.linalg.norm(user.tip(shoulder, elbow) - s)  # the locked arm's only reach
    off = {k: abs(np.linalg.norm(p - s) - radius) for k, p in user.targets.items()}
    unreachable = [k for k, d in off.items() if d > TASK.radius_m]
    assert unreachable, "the layout should have targets off the locked arm's sphere"
    locked = _episodes(user, LockedElbow, unreachable)
    assert not locked["touched"].any()
    assert (locked["closest_m"] > TASK.radius_m).all()


def test_same_seed_same_episodes(user, tmp_path):
    spec = ModelSpec(kind="cnn_lstm", n_inputs=3, n_outputs=2, conv_channels=4, lstm_hidden=8)
    scaling = pd.DataFrame(
        {
            "column": ["sh_x", "sh_y", "sh_z", "el_x", "el_y"],
            "center_deg": [0.0, 40.0, 20.0, 40.0, 90.0],
            "half_range_deg": [30.0, 60.0, 40.0, 40.0, 60.0],
        }
    )
    extra = realtime_extra(["sh_x", "sh_y", "sh_z"], scaling, outputs=["el_x", "el_y"])
    save_model(tmp_path / "m.pt", build_model(spec, seed=0), spec, extra)
    export_torchscript(tmp_path / "m.pt", tmp_path / "m.ts")
    exports = {"tiny": load_realtime(tmp_path / "m.ts")}
    task = TaskConfig(time_limit_s=1.0, return_limit_s=0.5)
    runs = [
        run_subject(
            user,
            "S01",
            exports,
            live_cfg=None,
            control=CONTROL,
            task=task,
            tau_s=0.1,
            repetitions=1,
            seed=SEED,
        )["episodes"]
        for _ in range(2)
    ]
    pd.testing.assert_frame_equal(runs[0], runs[1])
    assert set(runs[0]["condition"]) == {"intact", "locked", "tiny"}
    table = conditions_table(runs[0])
    assert table["condition"].tolist() == ["intact", "tiny", "locked"]
    intact = runs[0][runs[0]["condition"] == "intact"]
    assert (intact["shoulder_excursion_deg"] == 0).all()


def test_reversals_count_oscillation_not_a_stop():
    t = np.linspace(0, 1, 120)
    assert reversals(30 * t, min_deg=0.5) == 0
    assert reversals(5 * np.sin(np.pi * t), min_deg=0.5) == 1
    assert reversals(2 * np.sin(2 * np.pi * 3 * t), min_deg=0.5) >= 5


def test_scalar_minimum_jerk_is_the_cohorts():
    from synergy_elbow.closed_loop.user import min_jerk
    from synergy_elbow.cohort.trajectory import minimum_jerk

    tau = np.linspace(-0.2, 1.2, 57)
    np.testing.assert_allclose([min_jerk(float(t)) for t in tau], minimum_jerk(tau), atol=1e-15)


CONTEXT = {"synthetic": True, "exports": ["g_6dof"], "animation_subject": "S02"}


@pytest.mark.parametrize("cls", [ClosedLoopStudy3Slice, SummariseClosedLoopStudy3Slice])
def test_closed_loop_slices_hold_the_configs_values(cls):
    config = validate_config({"study3": {"closed_loop": {"hold_s": 1, "animation_fps": 20}}})
    raw = cls.of(config, **CONTEXT)
    cfg = cls.model_validate(raw)
    assert cfg.dump() == raw
    loop = ClosedLoopConfig.model_validate(config["study3"]["closed_loop"])
    expected = {
        **CONTEXT,
        "cohort": CohortConfig.model_validate(config["data"]["synthetic"]),
        "radius_m": config["study3"]["touch_radius_m"],
        "animation_fps": 20,
        "closed_loop": {k: v for k, v in dict(loop).items() if k in EpisodeConfig.model_fields},
    }
    for name in cls.model_fields:
        value = getattr(cfg, name)
        value = dict(value) if name == "closed_loop" else value
        assert value == expected[name], name
    with pytest.raises(ValidationError, match="extra"):
        cls.model_validate({**raw, "seed": 1})


def test_episodes_read_the_closed_loop_config_but_not_whom_to_animate():
    config = validate_config({"study3": {"closed_loop": {"hold_s": 1, "feedback_delay_s": 0.1}}})
    cfg = ClosedLoopStudy3Slice.model_validate(ClosedLoopStudy3Slice.of(config, **CONTEXT))
    assert not {"subjects", "animation_subject", "animation_fps"} & set(EpisodeConfig.model_fields)
    control, task, tau_s = configs(cfg)
    assert control == ControlConfig(feedback_delay_s=0.1)
    assert task == TaskConfig(radius_m=0.05, hold_s=1.0)
    assert type(task.hold_s) is float and tau_s == 0.1
