"""The closed-loop virtual amputee: bounds, the oracle, geometry, determinism."""

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from synergy_elbow.closed_loop.figures import conditions_table, summary_markdown
from synergy_elbow.closed_loop.run import (
    configs,
    episode_noise,
    run_subject,
    run_users,
    sources,
    with_excursions,
)
from synergy_elbow.closed_loop.sim import (
    IntactElbow,
    LockedElbow,
    reversals,
    run_episode,
)
from synergy_elbow.closed_loop.slices import (
    EPISODE_ONLY,
    ClosedLoopStudy3Slice,
    ControlConfig,
    EpisodeConfig,
    SummariseClosedLoopStudy3Slice,
    TaskConfig,
)
from synergy_elbow.closed_loop.user import make_user
from synergy_elbow.cohort.params import CohortConfig
from synergy_elbow.models import ModelSpec, build_model
from synergy_elbow.plumbing.config import validate_config
from synergy_elbow.plumbing.tables import validate
from synergy_elbow.realtime.export import export_torchscript, load_realtime
from synergy_elbow.studies.study3.settings import ClosedLoopConfig, GoalErrorConfig
from synergy_elbow.train import realtime_extra, save_model

SEED = 20230401
TASK = TaskConfig(time_limit_s=3.0, return_limit_s=1.0)
CONTROL = ControlConfig()


@pytest.fixture(scope="module")
def user():
    return make_user(CohortConfig(), SEED, "S01")


def _episodes(user, make_source, targets=range(1, 9), control=CONTROL):
    rows = []
    for target in targets:
        noise = episode_noise(SEED, "S01", target, 1)
        found, _ = run_episode(user, make_source(), target, control=control, task=TASK, noise=noise)
        rows.append({"target": target, **found})
    return pd.DataFrame(rows).set_index("target")


def _condition(user, name, tau_s=0.1):
    """A condition's elbow source exactly as the workflow builds it."""
    return sources(user, {}, live_cfg=None, control=CONTROL, task=TASK, tau_s=tau_s)[name]


def test_fingertip_of_the_mujoco_arm_is_the_kinematics_fingertip_at_many_poses(user):
    from synergy_elbow.kinematics import fingertip

    rng = np.random.default_rng(0)
    for _ in range(200):
        angles = {j: float(rng.uniform(*user.range_deg[j])) for j in user.range_deg}
        shoulder = np.array([angles[j] for j in ("sh_x", "sh_y", "sh_z")])
        elbow = np.array([angles["el_x"], angles["el_y"]])
        expected = fingertip(
            {k: angles[k] for k in ("sh_x", "sh_y", "sh_z", "el_x", "el_y")}, user.traits.segments
        )
        np.testing.assert_allclose(user.tip(shoulder, elbow), expected, atol=1e-6)


def test_intact_user_reaches_every_target_in_about_the_planned_time(user):
    intact = _episodes(user, lambda: IntactElbow(user))
    assert intact["touched"].all()
    assert (intact["path_ratio"] < 1.3).all()
    # a corrective re-plan continues the movement under way, so the touch comes between
    # the planned path's entry into the radius and just after its end (the old re-plans,
    # restarting from rest, took about twice the planned time)
    from scipy.optimize import brentq

    from synergy_elbow.closed_loop.user import min_jerk

    for target, row in intact.iterrows():
        share = 1 - TASK.radius_m / float(np.linalg.norm(user.targets[target] - user.rest_tip))
        tau = brentq(lambda x, share=share: min_jerk(x) - share, 0.0, 1.0)
        entry_s, end_s = tau * row["planned_time_s"], row["planned_time_s"]
        assert entry_s - 0.05 < row["movement_time_s"] < end_s + 0.1, (target, entry_s, end_s)


def test_the_oracle_on_the_models_path_reaches_every_target(user):
    """A perfect predictor through the models' path (seen with the visual delay, the
    actuator lag): the simulator must let it touch every target before any model is
    judged (it touched 4 of 8 when re-plans restarted from rest)."""
    oracle = _episodes(user, lambda: _condition(user, "oracle"))
    assert oracle["touched"].all()
    assert not _condition(user, "oracle").proprioceptive


def test_every_condition_shares_the_users_noise(user, tmp_path):
    """The reach durations and the motor noise are the same draws in every condition; a
    predictor's sensor noise comes from its own stream."""
    a, b = episode_noise(SEED, "S01", 3, 1), episode_noise(SEED, "S01", 3, 1)
    b.sensor.standard_normal(10_000)  # a predictor streamed many frames
    np.testing.assert_array_equal(a.motor.standard_normal(30), b.motor.standard_normal(30))
    np.testing.assert_array_equal(a.timing.random(3), b.timing.random(3))
    runs = _tiny_run(user, tmp_path, task=TaskConfig(time_limit_s=1.0, return_limit_s=0.5))
    planned = runs.pivot(index="target", columns="condition", values="planned_time_s")
    assert planned.nunique(axis=1).eq(1).all(), planned


def test_without_a_trunk_a_locked_elbow_fails_the_targets_it_cannot_reach(user):
    shoulder, elbow = user.rest()
    s = np.asarray(user.traits.segments.shoulder)
    radius = np.linalg.norm(user.tip(shoulder, elbow) - s)  # the locked arm's only reach
    off = {k: abs(np.linalg.norm(p - s) - radius) for k, p in user.targets.items()}
    unreachable = [k for k, d in off.items() if d > TASK.radius_m]
    assert unreachable, "the layout should have targets off the locked arm's sphere"
    locked = _episodes(user, LockedElbow, unreachable, control=ControlConfig(trunk=False))
    assert not locked["touched"].any()
    assert (locked["closest_m"] > TASK.radius_m).all()


def _tiny_exports(tmp_path):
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
    return {"tiny": load_realtime(tmp_path / "m.ts")}


def _tiny_run(user, tmp_path, *, task):
    out = run_subject(
        user,
        "S01",
        _tiny_exports(tmp_path),
        live_cfg=None,
        control=CONTROL,
        task=task,
        tau_s=0.1,
        repetitions=1,
        seed=SEED,
    )
    for key in ("episodes", "frames"):  # the tables the rule writes hold their schemas
        validate(out[key], f"closed_loop_{key}")
    return out["episodes"]


def test_users_stepped_together_are_the_users_alone(tmp_path):
    """Lockstep (one batched forward pass per export and frame over every user's chain)
    changes nothing but float rounding: the same touches and times, the same frames to
    1e-6 deg, the learning kept along each user's own chain (two blocks)."""
    from dataclasses import replace

    users = {
        s: replace(u, targets={k: u.targets[k] for k in (2, 7)})
        for s in ("S01", "S02", "S03")
        for u in [make_user(CohortConfig(), SEED, s)]
    }
    kw = {
        "live_cfg": None,
        "control": CONTROL,
        "task": TaskConfig(time_limit_s=1.0, return_limit_s=0.3),
        "tau_s": 0.1,
        "repetitions": 2,
        "seed": SEED,
        "only": ["tiny", "locked"],
    }
    exports = _tiny_exports(tmp_path)
    together = run_users(users, exports, **kw)
    alone = [run_users({s: u}, exports, **kw) for s, u in users.items()]
    for key in ("episodes", "frames"):
        validate(together[key], "closed_loop_runs" if key == "episodes" else "closed_loop_frames")
        one = pd.concat([a[key] for a in alone], ignore_index=True)
        assert together[key].shape == one.shape
        numeric = one.select_dtypes("number").columns
        np.testing.assert_allclose(together[key][numeric], one[numeric], atol=1e-6, rtol=0)
        other = one.columns.difference(numeric)
        pd.testing.assert_frame_equal(together[key][other], one[other])
    episodes = together["episodes"]
    assert list(dict.fromkeys(episodes["subject"])) == list(users)
    assert set(episodes["block"]) == {1, 2}
    with pytest.raises(ValueError, match="not among"):
        run_users(users, exports, **{**kw, "only": ["g_6dof"]})


def test_excursions_need_the_intact_reference():
    rows = pd.DataFrame(
        {
            "condition": ["intact", "locked", "locked"],
            "subject": ["S01", "S01", "S02"],
            "target": [1, 1, 1],
            "repetition": [1, 1, 1],
            "shoulder_range_deg": [10.0, 14.0, 3.0],
            "trunk_range_deg": [1.0, 5.0, 2.0],
        }
    )
    out = with_excursions(rows.iloc[:2])
    assert out["shoulder_excursion_deg"].tolist() == [0.0, 4.0]
    assert out["trunk_excursion_deg"].tolist() == [0.0, 4.0]
    with pytest.raises(ValueError, match="no intact episode"):
        with_excursions(rows)


def test_same_seed_same_episodes(user, tmp_path):
    task = TaskConfig(time_limit_s=1.0, return_limit_s=0.5)
    runs = [_tiny_run(user, tmp_path, task=task) for _ in range(2)]
    pd.testing.assert_frame_equal(runs[0], runs[1])
    assert set(runs[0]["condition"]) == {"intact", "oracle", "locked", "compensation", "tiny"}
    table = conditions_table(runs[0])
    assert table["condition"].tolist() == ["intact", "oracle", "tiny", "compensation", "locked"]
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


CONTEXT = {
    "synthetic": True,
    "exports": ["g_6dof"],
    "animation_subject": "S02",
    "users": ["S01", "S02"],
}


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
        "goal_errors": {
            k: GoalErrorConfig.model_validate(v) for k, v in config["study3"]["goal_errors"].items()
        },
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


def test_every_episode_setting_has_one_definition_and_a_reader():
    """The models are cut from the config's own fields (same defaults, bounds); together
    with the two episode-only keys they are every key the episodes read, so a renamed or
    new key cannot fall back to a second default or go unread."""
    fields = set(ControlConfig.model_fields) | set(TaskConfig.model_fields) - {"radius_m"}
    assert fields | set(EPISODE_ONLY) == set(EpisodeConfig.model_fields)
    for name, field in ControlConfig.model_fields.items():
        source = ClosedLoopConfig.model_fields[name]
        assert (field.default, field.metadata, field.description) == (
            source.default,
            source.metadata,
            source.description,
        )
    with pytest.raises(ValidationError, match="extra"):
        ControlConfig(feedback_delay=0.1)
    from synergy_elbow.plumbing.settings import part_of

    with pytest.raises(TypeError, match="hold"):  # a key renamed in the config
        part_of("TaskConfig", ClosedLoopConfig, keep=("hold", "swing_deg"))


# --- the seated trunk and the internal model of the prosthesis --------------------------------


def test_the_trunk_jacobian_is_the_fingertips_derivative(user):
    rng = np.random.default_rng(1)
    for _ in range(20):
        shoulder = rng.uniform(-30, 60, 3)
        elbow = np.array([rng.uniform(-40, 40), rng.uniform(20, 120)])
        trunk = rng.uniform(-15, 15, 3)
        J = user.jacobian(shoulder, elbow, trunk)
        q = np.concatenate([shoulder, trunk, elbow])
        for k in range(8):
            h = np.zeros(8)
            h[k] = 1e-3  # deg
            plus, minus = q + h, q - h
            diff = user.tip(plus[:3], plus[6:], plus[3:6]) - user.tip(
                minus[:3], minus[6:], minus[3:6]
            )
            np.testing.assert_allclose(J[:, k], diff / np.deg2rad(2e-3), atol=1e-5)


def test_a_forward_trunk_flexion_is_the_cohorts_lean(user):
    from synergy_elbow.closed_loop.user import trunk_matrix
    from synergy_elbow.cohort.geometry import lean_matrix

    np.testing.assert_allclose(trunk_matrix([20.0, 0, 0]), lean_matrix(np.array([20.0]))[0])
    shoulder = user.shoulder_centre(np.array([20.0, 0.0, 0.0]))
    upright = user.shoulder_centre(np.zeros(3))
    assert shoulder[0] > upright[0] + 0.1  # leaning forward moves the shoulder forward


def test_the_intact_user_keeps_the_trunk_still_and_a_locked_elbow_leans(user):
    """The arm first, the trunk for what it cannot do: the intact arm needs almost no
    trunk; a locked elbow reaches by leaning (and reaches nothing without a trunk)."""
    intact = _episodes(user, lambda: IntactElbow(user))
    locked = _episodes(user, LockedElbow)
    assert intact["trunk_flex_deg"].max() < 5 and intact["shoulder_displacement_cm"].max() < 5
    assert locked["touched"].mean() > 0.5
    assert (locked["trunk_range_deg"] > intact["trunk_range_deg"]).mean() > 0.5
    assert locked["trunk_flex_deg"].max() > 5
    still = _episodes(user, LockedElbow, control=ControlConfig(trunk=False))
    assert (still["trunk_range_deg"] == 0).all() and still["touched"].mean() < 0.5


def test_the_internal_model_learns_what_the_elbow_follows():
    """On an elbow that follows the intention (an oracle) the model learns A = 1, G = 0; on
    one that follows the shoulder, G; a still body teaches nothing."""
    from synergy_elbow.closed_loop.user import ElbowModel

    rng = np.random.default_rng(2)
    G = np.array([[0.5, 0.0, -0.3], [0.0, 0.8, 0.2]])
    oracle, coupled = ElbowModel(0.05), ElbowModel(0.05)
    for _ in range(3000):
        intended, shoulder = rng.normal(0, 10, 2), rng.normal(0, 20, 3)
        oracle.learn(intended, shoulder, intended)
        coupled.learn(intended, shoulder, G @ shoulder)
    np.testing.assert_allclose(oracle.A, np.eye(2), atol=0.02)
    np.testing.assert_allclose(oracle.G, 0, atol=0.02)
    np.testing.assert_allclose(coupled.G, G, atol=0.02)
    np.testing.assert_allclose(coupled.A, 0, atol=0.02)
    still = ElbowModel(0.05)
    for _ in range(100):
        still.learn(np.zeros(2), np.zeros(3), np.zeros(2))
    assert (still.M == 0).all()


def test_the_user_learns_the_prosthesis_across_reaches(user):
    """The internal model is kept across a user's episodes of one condition: after a block
    with the oracle it expects the elbow to follow its intention (it started naive)."""
    from synergy_elbow.closed_loop.user import ElbowModel

    model = ElbowModel(ControlConfig().learning_rate)
    for target in range(1, 9):
        source = _condition(user, "oracle")
        source.internal = model
        run_episode(
            user,
            source,
            target,
            control=CONTROL,
            task=TASK,
            noise=episode_noise(SEED, "S01", target, 1),
        )
    assert np.diag(model.A).min() > 0.1 and np.abs(model.G).max() < 0.1


def test_compensation_cancellation_hands_the_lean_over_to_the_elbow(user):
    """Legrand et al. 2021's strategy, no model: the elbow takes over the fingertip
    displacement the trunk's lean makes, so after a held touch the trunk is nearer upright
    than with a locked elbow, the elbow having moved instead."""
    task = TaskConfig(time_limit_s=3.0, return_limit_s=1.0, hold_s=1.0)
    ends = {}
    for name in ("locked", "compensation"):
        rows = []
        for target in range(1, 9):
            source = _condition(user, name)
            noise = episode_noise(SEED, "S01", target, 1)
            found, frames = run_episode(
                user, source, target, control=CONTROL, task=task, noise=noise
            )
            last = frames[frames["phase"] == "reach"].iloc[-1]
            lean = float(np.abs(last[["tr_flex", "tr_bend", "tr_rot"]]).sum())
            rows.append({"touched": found["touched"], "lean": lean, "el_y": last["el_y"]})
        ends[name] = pd.DataFrame(rows)
    assert ends["compensation"]["touched"].mean() >= 0.75
    assert ends["compensation"]["lean"].mean() < 0.6 * ends["locked"]["lean"].mean()
    rest = user.rest()[1][1]
    assert (ends["locked"]["el_y"] == rest).all()
    assert (ends["compensation"]["el_y"] - rest).abs().mean() > 10


def test_per_condition_spread_is_over_users_and_learning_is_per_block():
    """A planted effect: two users whose movement times differ by 0.2 s and fall by 0.1 s
    from block 1 to block 2; the tables recover the mean, the SD over users and the curve."""
    from synergy_elbow.closed_loop.figures import learning_table

    rows = []
    for subject, offset in (("S01", 0.0), ("S02", 0.2)):
        for block in (1, 2):
            for target in range(1, 9):
                for condition in ("intact", "oracle"):
                    rows.append(
                        {
                            "condition": condition,
                            "subject": subject,
                            "target": target,
                            "repetition": block,
                            "block": block,
                            "touched": not (
                                condition == "oracle" and subject == "S02" and target == 1
                            ),
                            "movement_time_s": 0.6 + offset - 0.1 * (block - 1),
                            "path_ratio": 1.25,
                            "shoulder_excursion_deg": 0.0,
                            "trunk_excursion_deg": 2.0 * (condition == "oracle"),
                            "shoulder_displacement_cm": 1.0,
                            "settled": True,
                        }
                    )
    episodes = pd.DataFrame(rows)
    table = conditions_table(episodes).set_index("condition")
    assert table.loc["intact", "movement_time_s"] == pytest.approx(0.65)
    assert table.loc["intact", "movement_time_s_sd_users"] == pytest.approx(0.2 / np.sqrt(2))
    assert table.loc["intact", "path_efficiency"] == pytest.approx(0.8)
    assert table.loc["oracle", "success_pct"] == pytest.approx(100 * 30 / 32)  # 1 of 8, twice
    assert table.loc["oracle", "success_pct_sd_users"] == pytest.approx(100 * (1 / 8) / np.sqrt(2))
    curve = learning_table(episodes).set_index(["condition", "block"])
    assert curve.loc[("intact", 1), "movement_time_s"] == pytest.approx(0.7)
    assert curve.loc[("intact", 2), "movement_time_s"] == pytest.approx(0.6)
    assert curve.loc[("oracle", 2), "trunk_excursion_deg"] == pytest.approx(2.0)
    # the summary judges the last block beside the whole run: a locked elbow that moves
    # like the intact user there meets the goal
    block2 = episodes[episodes["block"] == 2]
    locked = block2[block2["condition"] == "intact"].assign(condition="locked")
    late = conditions_table(pd.concat([block2, locked], ignore_index=True))
    text = summary_markdown(
        conditions_table(episodes), synthetic=True, renderer="none", radius_m=0.05
    )
    assert "In the last block" not in text
    # the oracle is set against the same goal: the bound on strategies that follow it
    oracle_line = next(x for x in text.splitlines() if x.startswith("The oracle against"))
    assert "success 94 %" in oracle_line and "**not met**" in oracle_line
    text = summary_markdown(
        conditions_table(episodes), synthetic=True, renderer="none", radius_m=0.05, last=(2, late)
    )
    assert "In the last block (block 2" in text and "`locked`" in text
    assert "1.00 of the intact user's" in text and "**met**" in text


def test_the_goal_is_judged_on_the_best_strategy_other_than_intact_and_oracle():
    from synergy_elbow.closed_loop.figures import goal_check

    table = pd.DataFrame(
        {
            "condition": ["intact", "oracle", "g_6dof", "compensation", "locked"],
            "success_pct": [100.0, 100.0, 99.5, 100.0, 60.0],
            "movement_time_s": [0.50, 0.52, 0.53, 0.70, 0.60],
            "trunk_excursion_deg": [0.0, 3.0, 2.0, 12.0, 15.0],
        }
    )
    goal = goal_check(table)
    assert goal["condition"] == "compensation"  # most touched first
    assert goal["met"] == {
        "success_pct": True,
        "movement_time_ratio": False,
        "trunk_excursion_deg": False,
    }
    better = goal_check(table[table["condition"] != "compensation"])
    assert better["condition"] == "g_6dof" and all(better["met"].values())
    oracle = goal_check(table, "oracle")  # a named condition, the oracle included
    assert oracle["condition"] == "oracle" and oracle["movement_time_ratio"] == 1.04
    assert all(oracle["met"].values())
    assert goal_check(table, "goal_6dof") == {}


def _goal_export(tmp_path):
    from synergy_elbow.goal import GOAL_COLUMNS

    columns = ["sh_x", "sh_y", "sh_z", *GOAL_COLUMNS]
    spec = ModelSpec(kind="cnn_lstm", n_inputs=6, n_outputs=2, conv_channels=4, lstm_hidden=8)
    scaling = pd.DataFrame(
        {
            "column": [*columns, "el_x", "el_y"],
            "center_deg": [0.0, 40.0, 20.0, 20.0, 0.0, 0.0, 40.0, 90.0],
            "half_range_deg": [30.0, 60.0, 40.0, 40.0, 40.0, 40.0, 40.0, 60.0],
        }
    )
    extra = realtime_extra(columns, scaling, outputs=["el_x", "el_y"])
    save_model(tmp_path / "goal.pt", build_model(spec, seed=0), spec, extra)
    export_torchscript(tmp_path / "goal.pt", tmp_path / "goal.ts")
    return load_realtime(tmp_path / "goal.ts")


def test_a_goal_model_is_streamed_the_target_from_the_moving_shoulder(user, tmp_path):
    """The goal columns carry the target relative to the shoulder in the thorax frame (cm),
    follow the trunk, and get no sensor noise; a vision error moves the located point."""
    from synergy_elbow.closed_loop.sim import LivePredictor
    from synergy_elbow.closed_loop.user import UPRIGHT
    from synergy_elbow.goal import VisionGoal
    from synergy_elbow.realtime.live import LiveRules

    module, meta = _goal_export(tmp_path)
    predictor = LivePredictor(module, meta, LiveRules(filter=False), noise_deg=2.0)
    predictor.aim(user, 4, np.random.default_rng(0))
    predictor.reset(np.random.default_rng(1))
    shoulder, _ = user.rest()
    head = user.head(None)
    lean = np.array([15.0, -5.0, 8.0])
    predictor(shoulder, head, None, lean)
    sent = predictor.handler.predictor.window_values()[-1]
    target = user.targets[4]
    expected = user.goal_cm(target, lean)
    np.testing.assert_allclose(sent[3:], expected, atol=1e-9)  # exact: no sensor noise
    assert not np.allclose(expected, user.goal_cm(target, UPRIGHT))  # the trunk moved it
    assert not np.allclose(sent[:3], shoulder)  # the angles do get the IMU's noise
    # a point of the thorax stays the same goal however the trunk turns
    p = np.array([0.3, 0.1, 0.2])
    np.testing.assert_allclose(user.goal_cm(user.to_world(p, lean), lean), user.goal_cm(p, UPRIGHT))
    off = LivePredictor(module, meta, LiveRules(), 0.0, VisionGoal(sd_cm=5.0))
    off.aim(user, 4, np.random.default_rng(0))
    error = np.linalg.norm(user.goal_cm(off.point, UPRIGHT) - user.goal_cm(target, UPRIGHT))
    assert 0 < error < 30


def test_goal_exports_run_clean_and_under_every_goal_error(user, tmp_path):
    from synergy_elbow.closed_loop.run import conditions
    from synergy_elbow.studies.study3.settings import GoalErrorConfig

    errors = {"noise5cm": GoalErrorConfig(sd_cm=5.0), "wrong10": GoalErrorConfig(wrong_share=0.1)}
    exports = {"goal_6dof": _goal_export(tmp_path)}
    named = conditions(exports, errors)
    assert list(named) == ["goal_6dof", "goal_6dof@noise5cm", "goal_6dof@wrong10"]
    assert named["goal_6dof@wrong10"][1].wrong_share == 0.1
    from dataclasses import replace

    two = replace(user, targets={k: user.targets[k] for k in (1, 2)})  # two targets: fast
    out = run_subject(
        two,
        "S01",
        exports,
        live_cfg=None,
        control=CONTROL,
        task=TaskConfig(time_limit_s=0.5, return_limit_s=0.3),
        tau_s=0.1,
        repetitions=1,
        seed=SEED,
        goal_errors=errors,
    )
    validate(out["episodes"], "closed_loop_episodes")
    ran = set(out["episodes"]["condition"])
    assert set(named) <= ran
    planned = out["episodes"].pivot(index="target", columns="condition", values="planned_time_s")
    assert planned.nunique(axis=1).eq(1).all()  # the goal's stream leaves the others alone
    text = summary_markdown(
        conditions_table(out["episodes"]), synthetic=True, renderer="none", radius_m=0.05
    )
    assert "- `goal_6dof@wrong10`:" in text and "(the goal exact:" in text


def test_the_warm_up_without_answers_leaves_every_answer_exact(user, tmp_path):
    """The warm-up at rest skips the network on all but its last frame: the filter, the
    window and the frame rules see every frame, so every answer after is bit-identical."""
    from synergy_elbow.closed_loop.sim import LivePredictor
    from synergy_elbow.realtime.live import LiveRules

    module, meta = _goal_export(tmp_path)
    shoulder, _ = user.rest()
    head = user.head(None)
    runs = []
    for skip in (False, True):
        p = LivePredictor(module, meta, LiveRules(), noise_deg=0.5)
        p.aim(user, 2, np.random.default_rng(0))
        p.reset(np.random.default_rng(3))
        out = [p(shoulder, head, None, answer=not skip or k == 59) for k in range(60)]
        out += [p(shoulder + k, head, None) for k in range(20)]
        runs.append(np.array(out[59:]))
    np.testing.assert_array_equal(runs[0], runs[1])


# --- the per-frame user model against its reference formulas ----------------------------------


def _rotation(axis: int, rad: float) -> np.ndarray:
    """A right-handed rotation about the x (0), y (1) or z (2) axis."""
    c, s = np.cos(rad), np.sin(rad)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out = np.eye(3)
    out[i, i], out[i, j], out[j, i], out[j, j] = c, -s, s, c
    return out


def test_the_trunk_axes_are_the_exact_derivative_of_the_trunk_rotation():
    """``trunk_matrix`` is the product Ry(rot) Rx(bend) Rz(-flex) written out, and each
    trunk axis crossed with a point is that point's derivative: central differences of the
    rotation agree to 1e-6 relative at many trunk angles."""
    from synergy_elbow.closed_loop.user import trunk_axes, trunk_matrix

    rng = np.random.default_rng(3)
    for _ in range(500):
        trunk = rng.uniform(-90.0, 90.0, 3)
        flex, bend, rot = np.deg2rad(trunk)
        product = _rotation(1, rot) @ _rotation(0, bend) @ _rotation(2, -flex)
        rotation, axes = trunk_axes(trunk)
        np.testing.assert_allclose(rotation, product, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(trunk_matrix(trunk), rotation)
        p = rng.normal(size=3)
        for k in range(3):
            h = np.zeros(3)
            h[k] = 1e-4  # deg
            numeric = (trunk_matrix(trunk + h) - trunk_matrix(trunk - h)) @ p / np.deg2rad(2e-4)
            exact = np.cross(axes[:, k], rotation @ p)
            assert np.linalg.norm(exact - numeric) <= 1e-6 * np.linalg.norm(numeric)


def test_the_point_elbow_is_the_cohorts_posture_of_one_point():
    """The intact elbow of one point (``PointElbow``, float arithmetic) is ``arm_posture``'s
    on that point alone (a path of points would be unwrapped along it), in and out of the
    arm's reach, for able-bodied and amputee users."""
    from synergy_elbow.cohort.point import PointElbow
    from synergy_elbow.cohort.recording import arm_posture

    cohort = CohortConfig()
    rng = np.random.default_rng(4)
    for subject in ("S01", "S02", "A01"):
        u = make_user(cohort, SEED, subject)
        point = PointElbow.of(cohort, "P3", u.traits, u.rest_tip)
        tips = np.asarray(u.traits.segments.shoulder) + rng.uniform(-0.9, 0.9, (300, 3))
        alone = [arm_posture(cohort, "P3", u.traits, u.rest_tip, tip[None, :]) for tip in tips]
        expected = np.array([[a["el_x"][0], a["el_y"][0]] for a in alone])
        got = np.array([point(tip) for tip in tips])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
        trunk = np.array([10.0, -5.0, 7.0])
        np.testing.assert_allclose(
            u.intact_elbow(u.to_world(tips[0], trunk), trunk), expected[0], atol=1e-9
        )


def _reference_body_step(user, shoulder, trunk, elbow_seen, velocity, *, cfg, weights, dt, rng,
                         elbow_rate=None, coupling=None):  # fmt: skip
    """``user.body_step`` as first written: two damped-least-squares solves and a
    pseudo-inverse by ``np.linalg``, clipping joint by joint."""
    from synergy_elbow.closed_loop.user import SHOULDER_JOINTS, TRUNK_JOINTS

    def dls(J, v, w_inv):
        jw = J * w_inv
        return jw.T @ np.linalg.solve(jw @ J.T + cfg.damping_m**2 * np.eye(len(v)), v)

    J = user.jacobian(shoulder, elbow_seen, trunk)
    J_el = J[:, 6:]
    v = velocity * dt
    if elbow_rate is not None:
        v = v - J_el @ np.deg2rad(elbow_rate)
    J_sh = J[:, :3] if coupling is None else J[:, :3] + J_el @ coupling
    arm = dls(J_sh, v, np.ones(3))
    step = np.concatenate([arm, np.zeros(3)])
    if cfg.trunk:
        w_inv = 1.0 / weights[3:]
        lean = dls(J[:, 3:6], v - J_sh @ arm, w_inv)
        upright = -np.deg2rad(trunk) * cfg.posture_per_s * dt
        jw = J[:, 3:6] * w_inv
        pinv = jw.T @ np.linalg.solve(jw @ J[:, 3:6].T + cfg.damping_m**2 * np.eye(3), np.eye(3))
        step[3:] = lean + (np.eye(3) - pinv @ J[:, 3:6]) @ upright
    step = np.rad2deg(step)
    speed = np.array([cfg.max_speed_deg_s] * 3 + [cfg.trunk_max_speed_deg_s] * 3) * dt
    step = np.clip(step, -speed, speed)
    step = step + cfg.motor_noise * np.abs(step) * rng.standard_normal(6)
    new_shoulder = shoulder + step[:3]
    for k, j in enumerate(SHOULDER_JOINTS):
        new_shoulder[k] = min(max(new_shoulder[k], user.range_deg[j][0]), user.range_deg[j][1])
    if not cfg.trunk:
        return new_shoulder, trunk.copy()
    new_trunk = trunk + step[3:]
    for k, j in enumerate(TRUNK_JOINTS):
        lo, hi = cfg.trunk_range_deg[j]
        new_trunk[k] = min(max(new_trunk[k], lo), hi)
    return new_shoulder, new_trunk


def test_the_body_step_is_its_reference_formula(user):
    """One adjugate solve per system (the lean and its upright pull in one), array
    clipping: the reference's steps to 1e-9 relative, with and without the trunk, an own
    elbow rate and an expected coupling, the limits reached."""
    from synergy_elbow.closed_loop.user import body_step, effort_weights

    rng = np.random.default_rng(5)
    for control in (CONTROL, ControlConfig(trunk=False), ControlConfig(trunk_effort=0.2)):
        weights = effort_weights(user.traits, trunk_effort=control.trunk_effort)
        for k in range(100):
            args = (
                rng.uniform(-30, 60, 3),
                rng.uniform(-15, 15, 3),
                np.array([rng.uniform(-40, 40), rng.uniform(20, 120)]),
                rng.normal(0, 0.5 if k % 2 else 3.0, 3),  # fast ones hit the speed limits
            )
            extra = {} if k % 3 else {"elbow_rate": rng.normal(0, 0.5, 2)}
            if k % 4 == 1:
                extra["coupling"] = rng.normal(0, 0.3, (2, 3))
            kw = {"cfg": control, "weights": weights, "dt": 1 / 120, **extra}
            got = body_step(user, *args, rng=np.random.default_rng(k), **kw)
            ref = _reference_body_step(user, *args, rng=np.random.default_rng(k), **kw)
            for a, b in zip(got, ref, strict=True):
                np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


def test_the_plan_is_the_quintic_in_horner_form():
    """The planner's state (one product of the powers of tau with the coefficients) is the
    quintic's Horner evaluation, before, during and after the plan, and after a re-plan."""
    from synergy_elbow.closed_loop.user import Planner

    rng = np.random.default_rng(6)
    plan = Planner(rng.normal(size=3), rng.normal(size=3), 0.8)
    plan.replan(rng.normal(size=3), 0.3, min_s=0.2)
    p0, V, A2, c3, c4, c5 = plan._c
    for t in (*rng.uniform(0.0, 1.0, 50), 0.3, 0.8, 1.2):
        tau = min(max((t - plan.t0) / plan.T, 0.0), 1.0)
        pos = p0 + tau * (V + tau * (A2 + tau * (c3 + tau * (c4 + tau * c5))))
        vel = V + tau * (2 * A2 + tau * (3 * c3 + tau * (4 * c4 + tau * 5 * c5)))
        acc = 2 * A2 + tau * (6 * c3 + tau * (12 * c4 + tau * 20 * c5))
        if tau == 1.0:
            pos, vel, acc = plan.goal, 0 * vel, 0 * acc
        for a, b in zip(plan.state(t), (pos, vel / plan.T, acc / plan.T**2), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
