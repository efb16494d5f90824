"""Benchmark: the closed loop's CPU per simulated frame, per condition, and where it goes.

One default-cohort user, every target once, each condition without a model and the
realtime bench's full-size 6-input CNN-LSTM export with untrained weights (latency does
not depend on the weights); CPU seconds per 1/120 s frame, side by side in one run, with
the share of the user's own arm (the cohort's redundancy resolution, called once a frame
for the intention). Writes results/bench/closed_loop.json with the CPU model.

The lockstep lever (``realtime.predictor.lockstep``, as the stage's jobs run): the
model condition for ``--users`` users at once, one batched forward pass per frame, against
the same users one after another; CPU per episode frame, both in one run, and the largest
difference between the two runs' frames (float rounding of the batched pass).

The user model's pieces (``user_model_us``): CPU microseconds per call of each per-frame
call (``User.tip``, ``User.jacobian``, ``User.intact_elbow`` at a new point, ``body_step``,
``Planner.state``, ``ElbowModel.learn``) at random poses, the median of five runs.

Where the workflow has run the stage, it also reads the stage's own results: issue 26's goal
(``figures.goal_check``: the best strategy other than intact and oracle against 99 % success,
movement time within 10 % of the intact user's and trunk excursion within 5 deg of it,
every condition's three numbers beside it) from ``results/study3/closed_loop/
conditions.parquet``, and the stage's CPU seconds from Snakemake's benchmark files.

    .venv/bin/python bench/bench_closed_loop.py [--subject S01] [--targets 8] [--users 7]
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from bench_realtime import default_model
from common import ROOT, cpu_model

from synergy_elbow.closed_loop.run import episode_noise, run_users, sources
from synergy_elbow.closed_loop.sim import run_episode
from synergy_elbow.closed_loop.slices import ControlConfig, TaskConfig
from synergy_elbow.closed_loop.user import ElbowModel, make_user
from synergy_elbow.plumbing.config import Config
from synergy_elbow.realtime.export import load_realtime


def _time(user, name, exports, *, control, task, targets, seed) -> dict:
    frames, cpu = 0, 0.0
    arm_calls = [0]
    original = user._posture  # the redundancy resolution a computed call runs

    def counted(*args, **kwargs):
        arm_calls[0] += 1
        return original(*args, **kwargs)

    user._posture = counted
    learned = None if name == "intact" else ElbowModel(control.learning_rate)  # as run_subject
    try:
        for target in range(1, targets + 1):
            source = sources(user, exports, live_cfg=None, control=control, task=task, tau_s=0.1)[
                name
            ]
            source.internal = learned
            noise = episode_noise(seed, "bench", target, 1)
            start = time.process_time()
            _, path = run_episode(user, source, target, control=control, task=task, noise=noise)
            cpu += time.process_time() - start
            frames += len(path)
    finally:
        user._posture = original
    return {
        "frames": frames,
        "cpu_s": cpu,
        "us_per_frame": 1e6 * cpu / frames,
        "arm_calls": arm_calls[0],
    }


def user_model_us(user, control, *, calls: int = 400, repeats: int = 5) -> dict:
    """CPU microseconds per call of each piece of the per-frame user model (median of
    ``repeats`` runs of ``calls`` calls at random poses; a new fingertip point each call)."""
    from synergy_elbow.closed_loop.user import Planner, body_step, effort_weights

    rng = np.random.default_rng(0)
    shoulder = rng.uniform(-30, 60, (calls, 3))
    elbow = np.column_stack([rng.uniform(-40, 40, calls), rng.uniform(20, 120, calls)])
    trunk = rng.uniform(-15, 15, (calls, 3))
    velocity = rng.normal(0, 0.3, (calls, 3))
    points = user.rest_tip + rng.uniform(-0.2, 0.2, (calls, 3))
    weights = effort_weights(user.traits, trunk_effort=control.trunk_effort)
    motor = np.random.default_rng(1)
    planner = Planner(user.rest_tip, points[0], 0.8)
    model = ElbowModel(control.learning_rate)
    pieces = {
        "tip": lambda k: user.tip(shoulder[k], elbow[k], trunk[k]),
        "jacobian": lambda k: user.jacobian(shoulder[k], elbow[k], trunk[k]),
        "intact_elbow": lambda k: user.intact_elbow(points[k], trunk[k]),
        "body_step": lambda k: body_step(
            user,
            shoulder[k],
            trunk[k],
            elbow[k],
            velocity[k],
            cfg=control,
            weights=weights,
            dt=1 / 120,
            rng=motor,
            elbow_rate=velocity[k, :2],
            coupling=0.1 * velocity[k, None, :].repeat(2, 0),
        ),
        "planner_state": lambda k: planner.state(k / calls),
        "elbow_model_learn": lambda k: model.learn(elbow[k], shoulder[k], elbow[k]),
    }
    out = {}
    for name, piece in pieces.items():
        runs = []
        for _ in range(repeats):
            start = time.process_time()
            for k in range(calls):
                piece(k)
            runs.append(1e6 * (time.process_time() - start) / calls)
        out[name] = round(float(np.median(runs)), 1)
    return out


def _lockstep(cfg, exports, *, users: int, targets: int, control, task) -> dict:
    """CPU per episode frame of the model condition for ``users`` users stepped together
    against one after another (the same episodes)."""
    from dataclasses import replace

    names = [f"S{k:02d}" for k in range(1, users + 1)]
    people = {}
    for s in names:
        u = make_user(cfg.data.synthetic, cfg.seed, s)
        people[s] = replace(u, targets={k: u.targets[k] for k in range(1, targets + 1)})
    kw = {
        "live_cfg": None,
        "control": control,
        "task": task,
        "tau_s": 0.1,
        "repetitions": 1,
        "seed": cfg.seed,
        "only": ["model"],
    }
    start = time.process_time()
    together = run_users(people, exports, **kw)
    cpu_together = time.process_time() - start
    start = time.process_time()
    alone = [run_users({s: u}, exports, **kw)["frames"] for s, u in people.items()]
    cpu_alone = time.process_time() - start
    import pandas as pd

    one = pd.concat(alone, ignore_index=True)
    numeric = one.select_dtypes("number").columns
    frames = len(one)
    return {
        "users": users,
        "frames": frames,
        "together_us_per_frame": round(1e6 * cpu_together / frames, 1),
        "alone_us_per_frame": round(1e6 * cpu_alone / frames, 1),
        "speed_up": round(cpu_alone / cpu_together, 2),
        "max_abs_diff": float((together["frames"][numeric] - one[numeric]).abs().max().max()),
    }


def stage_results() -> dict:
    """The goal check and the stage's CPU from the last workflow run, where there is one."""
    import pandas as pd

    from synergy_elbow.closed_loop.figures import GOAL, goal_check

    out: dict = {}
    table_path = ROOT / "results" / "study3" / "closed_loop" / "conditions.parquet"
    if table_path.is_file():
        table = pd.read_parquet(table_path)
        intact = float(table.set_index("condition").loc["intact", "movement_time_s"])
        out["goal"] = {"criteria": GOAL, **goal_check(table)}
        out["conditions_measured"] = {
            r.condition: {
                "success_pct": round(float(r.success_pct), 1),
                "movement_time_ratio": round(float(r.movement_time_s) / intact, 3),
                "trunk_excursion_deg": round(float(r.trunk_excursion_deg), 2),
            }
            for r in table.itertuples()
        }
        out["conditions_source"] = str(table_path.relative_to(ROOT))
    from synergy_elbow.closed_loop.slices import groups

    folder = ROOT / "results" / "benchmarks" / "study3" / "closed_loop_study3"
    bench = [folder / f"{g}.tsv" for g in groups(Config().study3.export)]
    if all(p.is_file() for p in bench):
        # wall seconds of one-thread jobs: their CPU, which the job server's hand-over
        # hides from Snakemake's cpu_time (it counts the thin client)
        walls = {p.stem: round(float(pd.read_csv(p, sep="\t")["s"].iloc[-1]), 1) for p in bench}
        out["stage_wall_s"] = {"closed_loop_study3": round(sum(walls.values()), 1), **walls}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--subject", default="S01")
    parser.add_argument("--targets", type=int, default=8)
    parser.add_argument("--users", type=int, default=7, help="users stepped in lockstep")
    args = parser.parse_args()
    torch.set_num_threads(1)
    cfg = Config()
    user = make_user(cfg.data.synthetic, cfg.seed, args.subject)
    control, task = ControlConfig(), TaskConfig()
    tip = user.rest_tip
    start = time.process_time()
    for _ in range(200):
        user.intact_elbow(tip + 1e-9 * _)  # a new point each call (the last is kept)
    arm_us = 1e6 * (time.process_time() - start) / 200
    with tempfile.TemporaryDirectory() as tmp:
        exports = {"model": load_realtime(default_model(Path(tmp), variant="float32"))}
        rows = {
            name: _time(
                user, name, exports, control=control, task=task, targets=args.targets, seed=cfg.seed
            )
            for name in ("intact", "oracle", "locked", "compensation", "model")
        }
        lock = _lockstep(
            cfg, exports, users=args.users, targets=args.targets, control=control, task=task
        )
    for row in rows.values():
        row["arm_share"] = row["arm_calls"] * arm_us / 1e6 / row["cpu_s"]
    base = rows["locked"]["us_per_frame"]
    result = {
        "benchmark": "closed_loop",
        "what": f"{args.subject}, {args.targets} targets, 1 repetition, default user model",
        "cpu_model": cpu_model(),
        "intact_elbow_us": round(arm_us, 1),
        "user_model_us": user_model_us(user, control),
        "conditions": {
            k: {
                **{m: round(v, 4) for m, v in r.items()},
                "vs_locked": round(r["us_per_frame"] / base, 2),
            }
            for k, r in rows.items()
        },
        "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "frame_s": 1 / 120,
        "real_time_factor_model": round(rows["model"]["us_per_frame"] / 1e6 * 120, 3),
        "lockstep": lock,
        "numpy": np.__version__,
        **stage_results(),
    }
    out = ROOT / "results" / "bench" / "closed_loop.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
