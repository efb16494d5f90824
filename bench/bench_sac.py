"""Benchmark: the reaching environment and SAC training, SB3 defaults vs the project's config.

Writes results/bench/sac.json with

* ``env``: raw environment steps/s under uniformly random actions;
* ``sac``: for each configuration (``sb3_defaults``: 256 x 256 MLP, one gradient step per
  environment step, lr 3e-4, torch's default thread count; ``project``:
  ``synergy_elbow.drl.sac.SacConfig()``) the environment steps/s of ``train_sac`` for the
  same number of steps, the extrapolated time of 200,000 steps, and the final policy's mean
  fingertip error on a one-repetition P2 rollout (8 targets, deterministic actions);
  ``sb3_defaults_1thread`` (on request) separates the thread effect from the update effect;
  ``project_fused_adam``, ``project_bf16`` and ``project_fused_adam_bf16`` (on request) are
  the project's config with a lever applied (``VARIANTS``), each with its CPU seconds.

The load average before and after is recorded: the numbers are only comparable on a quiet
machine.

    .venv/bin/python bench/bench_sac.py [--steps 4000] [--configs sb3_defaults project]
"""

import argparse
import json
import os
import platform
import time
from pathlib import Path

import torch
from common import cpu_model

from synergy_elbow.drl.env import ReachArmEnv
from synergy_elbow.drl.rollout import run_rollout
from synergy_elbow.drl.sac import SB3_DEFAULTS, SacConfig, train_sac

ROOT = Path(__file__).resolve().parents[1]
SEED = 20230401
CONFIGS = {
    "sb3_defaults": SB3_DEFAULTS,
    "sb3_defaults_1thread": SB3_DEFAULTS.model_copy(update={"torch_threads": 1}),
    "project": SacConfig(),
}
DEFAULT_CONFIGS = ["sb3_defaults", "project"]


def fused_adam(model) -> None:
    """torch's fused CPU Adam for the actor, the critics and the entropy temperature (one
    kernel for all of an optimiser's tensors; the same update rule as the per-tensor loop)."""
    for owner, name in (
        (model.actor, "optimizer"),
        (model.critic, "optimizer"),
        (model, "ent_coef_optimizer"),
    ):
        old = getattr(owner, name)
        group = old.param_groups[0]
        setattr(owner, name, torch.optim.Adam(group["params"], lr=group["lr"], fused=True))


def bf16_updates(model) -> None:
    """The gradient updates' forward passes under bf16 autocast (AMX where the CPU has it;
    fp32 weights, Adam state and the collected rollouts)."""
    train = model.train

    def autocast_train(*args, **kwargs):
        with torch.autocast("cpu", dtype=torch.bfloat16):
            return train(*args, **kwargs)

    model.train = autocast_train


#: levers measured on the project's config (bench only: the workflow trains as ``project``)
VARIANTS = {
    "project_fused_adam": fused_adam,
    "project_bf16": bf16_updates,
    "project_fused_adam_bf16": lambda m: (fused_adam(m), bf16_updates(m)),
}
CONFIGS |= {name: SacConfig() for name in VARIANTS}


def env_rate(n_steps: int) -> float:
    """Environment steps/s with random actions (resets included)."""
    env = ReachArmEnv()
    env.reset(seed=SEED)
    env.action_space.seed(SEED)
    start = time.perf_counter()
    for _ in range(n_steps):
        if env.step(env.action_space.sample())[3]:
            env.reset()
    return n_steps / (time.perf_counter() - start)


def sac_run(name: str, cfg: SacConfig, n_steps: int) -> dict:
    """Train one configuration for ``n_steps`` and evaluate its tracking."""
    # a short run must still learn: the warm-up is at most a quarter of it
    cfg = cfg.model_copy(update={"learning_starts": min(cfg.learning_starts, n_steps // 4)})
    start = time.perf_counter()
    cpu = time.process_time()
    model, curve = train_sac(
        total_steps=n_steps,
        seed=SEED,
        sac_kwargs=cfg,
        progress=print,
        variant=VARIANTS.get(name),
    )
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the evaluation is not timed; spare the shared cores
    result = run_rollout(model, repetitions=1, seed=SEED)
    torch.set_num_threads(threads)
    rate = n_steps / seconds
    return {
        "config": name,
        "sac": cfg.model_dump(),
        "steps": n_steps,
        "seconds": round(seconds, 2),
        "cpu_s": round(cpu, 2),
        "steps_per_s": round(rate, 1),
        "projected_200k_min": round(200_000 / rate / 60, 1),
        "episodes": len(curve),
        "last_episode_error_m": float(curve["mean_fingertip_error_m"].iloc[-1])
        if len(curve)
        else None,
        "rollout_mean_error_m": float(result.tracking_error["mean_error_m"].mean()),
        "rollout_max_error_m": float(result.tracking_error["max_error_m"].max()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=4000, help="SAC steps per configuration")
    parser.add_argument("--env-steps", type=int, default=20_000, help="raw environment steps")
    parser.add_argument("--configs", nargs="+", default=DEFAULT_CONFIGS, choices=list(CONFIGS))
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "sac.json")
    args = parser.parse_args()
    load_before = os.getloadavg()
    report = {
        "machine": {
            "cpu_model": cpu_model(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "torch": torch.__version__,
            "torch_default_threads": torch.get_num_threads(),
            "loadavg_before": [round(v, 2) for v in load_before],
        },
        "env": {"steps": args.env_steps, "steps_per_s": round(env_rate(args.env_steps), 1)},
        "sac": [],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for name in args.configs:  # the JSON is rewritten after each configuration
        report["sac"].append(sac_run(name, CONFIGS[name], args.steps))
        args.out.write_text(json.dumps(report, indent=2))
    report["machine"]["loadavg_after"] = [round(v, 2) for v in os.getloadavg()]
    rates = {r["config"]: r["steps_per_s"] for r in report["sac"]}
    if {"sb3_defaults", "project"} <= set(rates):
        report["speedup"] = round(rates["project"] / rates["sb3_defaults"], 2)
    args.out.write_text(json.dumps(report, indent=2))
    print(json.dumps(report, indent=2, default=float))


if __name__ == "__main__":
    main()
