"""Benchmark: the network's own share of the real-time latency (no sockets, no parsing).

The full-size study-3 network (CNN-LSTM, conv 32 x 3, two LSTM layers of 256, 6 inputs,
3 outputs; untrained weights: the cost does not depend on them) runs once per frame on a
10-frame window, one torch thread, frames due every 1/120 s on an absolute schedule (as the
service sees them), in four forms side by side in one run: eager, TorchScript (what the
export writes), TorchScript frozen + ``optimize_for_inference``, and int8 dynamic
quantisation (``realtime.export.quantize_int8``). Per form: median, p99 and max of the
forward time. Writes results/bench/realtime_forward.json.

    .venv/bin/python bench/bench_realtime_forward.py [--frames 1200]

The latency goal of issue 6 (p99 < 2 ms) cannot be met by a service whose network alone
takes longer; this separates the model's floor from the service and the machine.
"""

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch

from synergy_elbow.models import ModelSpec, build_model
from synergy_elbow.realtime.export import quantize_int8

ROOT = Path(__file__).resolve().parents[1]
SPEC = ModelSpec("cnn_lstm", 6, 3, conv_channels=32, kernel_size=3, lstm_hidden=256)


def forms(net: torch.nn.Module, x: torch.Tensor) -> dict[str, torch.nn.Module]:
    traced = torch.jit.trace(net, x)
    frozen = torch.jit.optimize_for_inference(torch.jit.freeze(torch.jit.trace(net, x).eval()))
    return {
        "eager": net,
        "torchscript": traced,
        "frozen": frozen,
        "int8": torch.jit.trace(quantize_int8(net), x),
    }


def timed(module: torch.nn.Module, x: torch.Tensor, frames: int, rate_hz: float) -> dict:
    """Forward times (ms) of ``frames`` calls due every 1/rate_hz s."""
    times = np.empty(frames)
    with torch.inference_mode():
        for _ in range(50):
            module(x)
        t0 = time.perf_counter()
        for i in range(frames):
            due = t0 + i / rate_hz
            while (left := due - time.perf_counter()) > 0:
                time.sleep(left * 0.9)
            start = time.perf_counter()
            module(x)
            times[i] = time.perf_counter() - start
    ms = times * 1e3
    return {
        "median_ms": float(np.median(ms)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
        "mean_ms": float(ms.mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1200, help="frames per form [1200]")
    parser.add_argument("--rate-hz", type=float, default=120.0, help="frame rate [120]")
    parser.add_argument(
        "--out", type=Path, default=ROOT / "results" / "bench" / "realtime_forward.json"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    net = build_model(SPEC, seed=0).eval()
    x = torch.randn(1, 10, SPEC.n_inputs)
    load_before = os.getloadavg()
    results = {}
    for name, module in forms(net, x).items():
        results[name] = timed(module, x, args.frames, args.rate_hz)
        print(name, results[name], flush=True)
    report = {
        "spec": SPEC.to_dict(),
        "frames": args.frames,
        "rate_hz": args.rate_hz,
        "torch": torch.__version__,
        "machine": platform.platform(),
        "cpus": os.cpu_count(),
        "load_before": load_before,
        "load_after": os.getloadavg(),
        "forms": results,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(report, indent=2))
    os.replace(tmp, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
