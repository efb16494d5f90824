"""Benchmark: how far study 2's headline RMSEs move with the training seed, against how far
the faster arithmetic moves them (issue 15's ±5 % rule).

On a completed default run's data (``--workdir``), each named study-2 model (default: the
DRL-Model and one Human-Avg-Model) is trained again with ``--seeds`` seeds per arithmetic
(``fp32``: the workflow's per-tensor Adam in fp32, as study 2 runs; ``fp32_fused``: torch's
fused Adam; ``bf16_fused``: bf16 autocast of the forward pass and the fused Adam) and scored
as the workflow scores it (``rmse_deg_mean``: the mean RMSE of the model's rows, the value its
MLflow run logs and the summary averages). Seed 0 is the workflow's own seed, so the ``fp32``
run of seed 0 must reproduce the run's table bit for bit (checked and recorded). One process
per core, one thread each. Writes ``results/bench/study2_spread.json``.

    .venv/bin/python bench/bench_study2_spread.py --workdir /tmp/bf_s7 [--seeds 4]
"""

import argparse
import json
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml
from common import ROOT, cpu_model, write_json

ARMS = {
    "fp32": {"precision": "fp32", "fused_adam": False},
    "fp32_fused": {"precision": "fp32", "fused_adam": True},
    "bf16_fused": {"precision": "bf16", "fused_adam": True},
}


def _config(workdir: Path) -> dict:
    from synergy_elbow.plumbing.config import validate_config

    return validate_config(yaml.safe_load((workdir / "config.yaml").read_text()))


def _subjects(workdir: Path, config: dict) -> list[str]:
    from synergy_elbow.studies.study2.names import is_drl_subject

    pre = workdir / "results/preprocess" / config["study2"]["protocol"]
    found = sorted(p.name for p in pre.iterdir() if p.is_dir() and not is_drl_subject(p.name))
    test = config["study2"]["test_session"]
    return [s for s in found if (pre / s / f"{test}.movements.parquet").exists()]


def fit_one(workdir: str, name: str, arm: str, k: int) -> dict:
    """Train and score one model with seed number ``k`` under one arithmetic."""
    import torch

    from synergy_elbow.metrics import mean_rmse_rows
    from synergy_elbow.plumbing.tables import read_table, read_tables
    from synergy_elbow.seeding import model_seed
    from synergy_elbow.studies.study2.evaluate import evaluate_fitted
    from synergy_elbow.studies.study2.names import (
        evaluated_on,
        is_drl_subject,
        parse_model,
        training_sources,
    )
    from synergy_elbow.studies.study2.slices import TrainStudy2Slice
    from synergy_elbow.studies.study2.train import fit_named_model

    torch.set_num_threads(1)
    root = Path(workdir)
    config = _config(root)
    config["study2"]["training"] = {**config["study2"]["training"], **ARMS[arm]}
    cfg = TrainStudy2Slice.model_validate(TrainStudy2Slice.of(config))
    subjects = _subjects(root, config)
    pre = root / "results/preprocess" / config["study2"]["protocol"]
    tables = {}
    for table, whose in training_sources(name, subjects).items():
        if table == "averages":
            tables[table] = read_tables([pre / s / "averages.parquet" for s in whose], "averages")
        else:
            (s,) = whose
            session = "s1" if is_drl_subject(s) else cfg.train_session
            path = pre / s / f"{session}.movements.parquet"
            tables[table] = read_table(path, "movements")
    _, subject = parse_model(name)
    seed = model_seed(config["seed"] + k, subject, name)
    start = time.process_time()
    fitted = fit_named_model(
        name,
        cfg=cfg,
        seed=seed,
        averages=tables.get("averages"),
        movements=tables.get("movements"),
        drl_movements=tables.get("drl_movements"),
    )
    cpu_s = time.process_time() - start
    test = config["study2"]["test_session"]
    tests = [
        read_table(pre / s / f"{test}.movements.parquet", "movements")
        for s in evaluated_on(name, subjects)
    ]
    metrics = evaluate_fitted(fitted, tests, name=name)["metrics"]
    out = {"model": name, "arm": arm, "seed_k": k, "seed": seed, "cpu_s": round(cpu_s, 1)}
    out["rmse_deg_mean"] = float(mean_rmse_rows(metrics)["value"].mean())
    out["epochs"] = int(fitted.result.epochs_run)
    if arm == "fp32" and k == 0:  # the workflow's own model: the same numbers
        run = read_table(root / f"results/study2/scores/{name}.metrics.parquet", "study2_metrics")
        cols = ["test_subject", "dof", "metric", "value"]
        out["reproduces_the_run"] = bool(
            run[cols].reset_index(drop=True).equals(metrics[cols].reset_index(drop=True))
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=Path, required=True, help="a completed default run")
    parser.add_argument("--models", nargs="+", default=["DRL1", "HumanAvg_S01"])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "results/bench/study2_spread.json")
    args = parser.parse_args()
    tasks = [(m, a, k) for m in args.models for k in range(args.seeds) for a in args.arms]
    start = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as pool:
        futures = [pool.submit(fit_one, str(args.workdir), *t) for t in tasks]
        fits = [f.result() for f in futures]
    summary = {}
    for model in args.models:
        for arm in args.arms:
            values = [f["rmse_deg_mean"] for f in fits if f["model"] == model and f["arm"] == arm]
            cpu = [f["cpu_s"] for f in fits if f["model"] == model and f["arm"] == arm]
            summary[f"{model}.{arm}"] = {
                "rmse_deg": [round(v, 3) for v in values],
                "mean": round(statistics.mean(values), 3),
                "sd": round(statistics.stdev(values), 3) if len(values) > 1 else None,
                "range_pct_of_seed0": round(100 * (max(values) - min(values)) / values[0], 1),
                "cpu_s_mean": round(statistics.mean(cpu), 1),
            }
    result = {
        "cpu_model": cpu_model(),
        "workdir": str(args.workdir),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "wall_s": round(time.perf_counter() - start, 1),
        "jobs": args.jobs,
        "summary": summary,
        "fits": fits,
    }
    write_json(args.out, result)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
