"""Study 1's grid trained one model at a time (``train.train_model``, torch's fused LSTM)
against all models of one depth at once (``stacked_lstm.train_stacked``): CPU seconds for
the same epochs, side by side in one process. Writes ``results/bench/stacked.json``.

    python bench/bench_stacked.py

The data have study 1's shape (8 averaged movements of 100 samples, windows of 10, batch
128, 32 units, the 12 input-set x methodology shapes of one depth); every model runs exactly
``--epochs`` epochs (early stopping off), so both sides do the same arithmetic.
"""

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from common import cpu_model
from stacked_lstm import train_stacked

from synergy_elbow.models import ModelSpec, build_model
from synergy_elbow.train import TrainConfig, make_windows, train_model

ROOT = Path(__file__).resolve().parents[1]
SHAPES = [(n_in, n_out) for n_in in (2, 3, 4, 6) for n_out in (2, 1, 2)]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--epochs", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "results/bench/stacked.json")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    seqs = [rng.normal(size=(100, 6)).cumsum(0) * 0.05 for _ in range(8)]
    data = [make_windows([s[:, :i] for s in seqs], [s[:, :o] for s in seqs]) for i, o in SHAPES]
    cfg = TrainConfig(
        epochs=args.epochs, batch_size=128, learning_rate=3e-3, patience=args.epochs,
        min_epochs=args.epochs, min_delta=1e-5, val_fraction=0.2, val_block=50, seed=0,
    )  # fmt: skip
    cfgs = [replace(cfg, seed=i) for i in range(len(SHAPES))]

    def models(layers):
        specs = [ModelSpec("lstm", i, o, hidden_size=32, num_layers=layers) for i, o in SHAPES]
        return [build_model(spec, seed=k) for k, spec in enumerate(specs)]

    rows = []
    for layers in (1, 2, 3):
        alone, stacked = [], []
        for _ in range(args.repeats):
            start = time.process_time()
            for model, (x, y, index), c in zip(models(layers), data, cfgs, strict=True):
                train_model(model, x, y, c, index=index)
            alone.append(time.process_time() - start)
            start = time.process_time()
            xs, ys = [d[0] for d in data], [d[1] for d in data]
            train_stacked(models(layers), xs, ys, cfgs, index=data[0][2], split_seed=0)
            stacked.append(time.process_time() - start)
        rows.append(
            {
                "layers": layers,
                "models": len(SHAPES),
                "one_at_a_time_cpu_s": round(min(alone), 3),
                "stacked_cpu_s": round(min(stacked), 3),
                "speedup": round(min(alone) / min(stacked), 2),
            }
        )
        print(rows[-1])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    result = {"cpu_model": cpu_model(), "epochs": args.epochs, "windows": len(data[0][0])}
    args.out.write_text(json.dumps({**result, "by_depth": rows}, indent=2))


if __name__ == "__main__":
    main()
