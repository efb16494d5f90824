"""Benchmark: one Adam step on a study-1 LSTM's parameters (32 units, 6 inputs, 2 outputs,
1-3 layers), torch's per-tensor loop (its CPU default) against its fused CPU kernel
(``TrainConfig.fused_adam``), side by side in one process on one thread.
Writes results/bench/adam.json.

    .venv/bin/python bench/bench_adam.py [--steps 3000]
"""

import argparse
import json
import os
import time

import torch
from common import ROOT, cpu_model

from synergy_elbow.models import ModelSpec, build_model

KERNELS = {"per_tensor": {"foreach": False}, "fused": {"fused": True}}


def step_us(layers: int, kernel: dict, steps: int) -> float:
    """Mean microseconds of one ``opt.step()`` with fixed gradients."""
    torch.manual_seed(0)
    model = build_model(ModelSpec("lstm", 6, 2, hidden_size=32, num_layers=layers))
    params = list(model.parameters())
    for p in params:
        p.grad = torch.randn_like(p)
    opt = torch.optim.Adam(params, lr=3e-3, **kernel)
    for _ in range(50):
        opt.step()
    start = time.perf_counter()
    for _ in range(steps):
        opt.step()
    return (time.perf_counter() - start) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    for layers in (1, 2, 3):
        times = {name: step_us(layers, kw, args.steps) for name, kw in KERNELS.items()}
        rows.append(
            {"layers": layers, **{f"{k}_us": round(v, 1) for k, v in times.items()}}
            | {"speedup": round(times["per_tensor"] / times["fused"], 2)}
        )
        print(rows[-1], flush=True)
    out = ROOT / "results" / "bench" / "adam.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    result = {
        "benchmark": "adam",
        "cpu": cpu_model(),
        "torch": torch.__version__,
        "steps": args.steps,
        "load_avg": os.getloadavg(),
        "rows": rows,
    }
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(out)


if __name__ == "__main__":
    main()
