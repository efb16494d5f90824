"""One training step (forward, backward, Adam) in fp32 and under bf16 autocast, side by side
in one process, one thread: the study-2/3 CNN-LSTM (batch 256, window 10, 256 units) and
the study-1 LSTMs (batch 128, 32 units, 1-3 layers). CPU ms per step, GFLOP/s from the layer
shapes (``models.forward_flops``, a step = 3 forward passes) and the single-thread 2048²
sgemm peak. Writes ``results/bench/precision.json``.

    python bench/bench_precision.py [--steps 30]

bf16 pays only where the CPU has AMX (``train.cpu_has_amx``, recorded); elsewhere it is
emulated and slower, which is why ``training.precision: auto`` picks it only there.
"""

import argparse
import json
import time
from pathlib import Path

import torch
from bench_full import sgemm_peak
from common import cpu_model

from synergy_elbow.models import ModelSpec, build_model, forward_flops
from synergy_elbow.train import _epoch, cpu_has_amx

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "cnn_lstm_study2": (ModelSpec("cnn_lstm", 12, 2, conv_channels=32, lstm_hidden=256), 256),
    **{
        f"lstm_{n}layer_study1": (ModelSpec("lstm", 6, 2, hidden_size=32, num_layers=n), 128)
        for n in (1, 2, 3)
    },
}


def step_ms(spec: ModelSpec, batch: int, bf16: bool, steps: int) -> float:
    """CPU ms of one step of the project's trainer (``train._epoch`` on one full batch)."""
    model = build_model(spec, seed=0)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    x, y = torch.randn(batch, 10, spec.n_inputs), torch.randn(batch, spec.n_outputs)
    gen = torch.Generator().manual_seed(0)
    for i in range(steps + 3):
        if i == 3:
            start = time.process_time()
        _epoch(model, opt, x, y, 0, gen, bf16)
    return (time.process_time() - start) / steps * 1e3


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--out", type=Path, default=ROOT / "results/bench/precision.json")
    args = parser.parse_args()
    torch.set_num_threads(1)
    peak = sgemm_peak()
    rows = {}
    for name, (spec, batch) in CASES.items():
        flops = 3 * forward_flops(spec, 10) * batch
        fp32, bf16 = (step_ms(spec, batch, b, args.steps) for b in (False, True))
        rows[name] = {
            "fp32_ms": round(fp32, 2),
            "bf16_ms": round(bf16, 2),
            "speedup": round(fp32 / bf16, 2),
            "fp32_gflops": round(flops / fp32 / 1e6, 1),
            "fp32_share_of_peak": round(flops / fp32 / 1e6 / peak, 3),
            "bf16_gflops": round(flops / bf16 / 1e6, 1),
        }
        print(name, rows[name])
    result = {"cpu_model": cpu_model(), "amx": cpu_has_amx(), "sgemm_peak_gflops": round(peak, 1)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({**result, "steps": rows}, indent=2))


if __name__ == "__main__":
    main()
