"""Benchmark: one synthetic subject's study-1 grid (3 methodologies x 3 depths x 4 input sets
= 36 LSTMs) trained (a) the plain way and (b) with the project's trainer, on the same data.
Writes results/bench/study1_training.json (``--sweep``: study1_training_sweep.json).

(a) plain: ``nn.LSTM`` model, ``DataLoader`` (batch 64, shuffled), Adam at lr 1e-3, a fixed
200 epochs on all training windows, torch's default thread count, one model after another.
(b) project: ``synergy_elbow.train.fit_model`` with ``DEFAULT_LSTM``/``DEFAULT_TRAIN`` (one
thread, in-memory tensors, full batch, early stopping on a blocked validation split).

Training data: session d1 averaged per target (8 x 200 samples), scaled to [-1, 1]; test:
session d2's single movements scaled with the d1 scaling. RMSE in degrees on el_x and el_y
(mean of the two), after inverting the scaling (and the synergy reconstruction).

    .venv/bin/python bench/bench_study1_training.py [--quick] [--sweep] [--subject S01]
"""

import argparse
import itertools
import json
import os
import platform
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from torch.utils.data import DataLoader, TensorDataset

from synergy_elbow import preprocess as pp
from synergy_elbow.cohort import CohortConfig, generate_recording
from synergy_elbow.models import LSTMRegressor, ModelSpec
from synergy_elbow.studies.study1.names import INPUT_SETS, VELOCITY
from synergy_elbow.synergy import fit_synergies, stack_movements
from synergy_elbow.train import (
    DEFAULT_LSTM,
    DEFAULT_TRAIN,
    TrainConfig,
    fit_model,
    make_windows,
    predict,
)

ROOT = Path(__file__).resolve().parents[1]
FS_HZ = 120.0
N_SAMPLES = 200
SEED = 20230401
ARM = ["sh_x", "sh_y", "sh_z", "el_x", "el_y"]
ELBOW = ["el_x", "el_y"]
VEL = VELOCITY
INPUTS = {name: list(columns) for name, columns in INPUT_SETS.items()}
METHODS = ("direct", "syn1", "syn2")
SEGMENT = dict(threshold_frac=0.05, min_speed_deg_s=10, min_rest_s=0.6, min_duration_s=0.25)


# --- data --------------------------------------------------------------------------------------


def _movements(subject: str, session: str) -> pd.DataFrame:
    rec = generate_recording("P1", subject, session, cfg=CohortConfig(), seed=SEED)
    src = f"{subject}/{session}"
    checked = pp.check_recording(
        rec.samples, source=src, fs_hz=FS_HZ, max_gap_s=0.1, min_duration_s=1.0
    )
    filtered = pp.butterworth_lowpass(checked, cutoff_hz=10, order=6, fs_hz=FS_HZ)
    return pp.segment_recording(filtered, rec.events, source=src, fs_hz=FS_HZ, **SEGMENT)


def _averages_with_velocity(movements: pd.DataFrame) -> pd.DataFrame:
    """Per-target averages; velocities (deg/s) from the average over its mean duration."""
    avg = pp.average_movements(movements, n_samples=N_SAMPLES)
    duration_s = movements.groupby(["target", "movement"]).size().groupby("target").mean() / FS_HZ
    for target, rows in avg.groupby("target").groups.items():
        dt = duration_s[target] / (N_SAMPLES - 1)
        for vel, angle in VEL.items():
            avg.loc[rows, vel] = np.gradient(avg.loc[rows, angle].to_numpy(), dt)
    return avg


def _singles_with_velocity(movements: pd.DataFrame) -> list[pd.DataFrame]:
    out = []
    for _, m in movements.groupby("movement", sort=True):
        m = m.sort_values("sample").copy()
        for vel, angle in VEL.items():
            m[vel] = np.gradient(m[angle].to_numpy(), m["time_s"].to_numpy())
        out.append(m)
    return out


def prepare_subject(subject: str) -> dict:
    """Scaled training sequences (per target), test sequences (per movement), targets."""
    avg = _averages_with_velocity(_movements(subject, "d1"))
    scaling = pp.fit_scaling(avg, columns=ARM + list(VEL))
    train = pp.apply_scaling(avg, scaling).sort_values(["target", "sample"])
    tests = [
        pp.apply_scaling(m, scaling) for m in _singles_with_velocity(_movements(subject, "d2"))
    ]
    elbow = fit_synergies(stack_movements(train, columns=ELBOW))
    # SPEC §5 keeps 1 elbow synergy; force it where this subject's 85 % rule would keep 2
    first = float(elbow.explained_variance_ratio[0])
    syn = {
        "syn2": fit_synergies(stack_movements(train, columns=ARM)),
        "syn1": fit_synergies(
            stack_movements(train, columns=ELBOW), variance_threshold=first - 1e-9
        ),
    }
    return {"train": train, "tests": tests, "scaling": scaling, "syn": syn}


def _train_outputs(data: dict, method: str) -> list[np.ndarray]:
    train = data["train"]
    Y = train[ELBOW].to_numpy() if method == "direct" else data["syn"][method].C
    per_target = train.groupby("target", sort=True).size().to_numpy()
    return np.split(Y, np.cumsum(per_target)[:-1])


def _to_elbow_deg(data: dict, method: str, pred: np.ndarray) -> np.ndarray:
    if method == "direct":
        scaled = pred
    else:
        syn = data["syn"][method]
        full = syn.reconstruct(pred.astype(float))
        cols = ARM if method == "syn2" else ELBOW
        scaled = full[:, [cols.index(c) for c in ELBOW]]
    return pp.invert_scaling(scaled.astype(float), data["scaling"], columns=ELBOW)


def grid_case(data: dict, method: str, n_inputs: str) -> dict:
    """Windows of one (methodology, inputs) case: train X/Y/index, test X, truth (deg)."""
    cols = INPUTS[n_inputs]
    per_target = [g[cols].to_numpy() for _, g in data["train"].groupby("target", sort=True)]
    X, Y, index = make_windows(per_target, _train_outputs(data, method))
    Xte, _, _ = make_windows([m[cols].to_numpy() for m in data["tests"]], None)
    truth = np.concatenate([m[ELBOW].to_numpy() for m in data["tests"]])
    truth_deg = pp.invert_scaling(truth, data["scaling"], columns=ELBOW)
    return {"X": X, "Y": Y, "index": index, "X_test": Xte, "truth_deg": truth_deg}


def rmse_deg(data: dict, method: str, case: dict, pred: np.ndarray) -> float:
    err = _to_elbow_deg(data, method, pred) - case["truth_deg"]
    return float(np.sqrt(np.mean(err**2, axis=0)).mean())


# --- the two ways of training --------------------------------------------------------------------


def train_plain(
    case: dict, n_layers: int, hidden: int, *, epochs: int, seed: int
) -> torch.nn.Module:
    """The textbook loop: DataLoader, batch 64, fixed epochs, default threads."""
    torch.manual_seed(seed)
    X, Y = torch.from_numpy(case["X"]), torch.from_numpy(case["Y"])
    model = LSTMRegressor(
        X.shape[2], Y.shape[1], hidden_size=hidden, num_layers=n_layers, dropout=0.1
    )
    loader = DataLoader(TensorDataset(X, Y), batch_size=64, shuffle=True)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    for _ in range(epochs):
        model.train()
        for xb, yb in loader:
            opt.zero_grad()
            loss = torch.nn.functional.mse_loss(model(xb), yb)
            loss.backward()
            opt.step()
    return model.eval()


def train_project(case: dict, n_layers: int, cfg=DEFAULT_TRAIN, lstm=None):
    spec = ModelSpec(
        "lstm",
        case["X"].shape[2],
        case["Y"].shape[1],
        num_layers=n_layers,
        **(lstm or DEFAULT_LSTM),
    )
    return fit_model(spec, case["X"], case["Y"], cfg, index=case["index"])


def _grid(quick: bool) -> list[tuple[str, int, int]]:
    if quick:
        return [("direct", 2, 6), ("syn2", 1, 2), ("syn1", 3, 4)]
    return list(itertools.product(METHODS, (1, 2, 3), INPUTS))


def train_one(way: str, data: dict, key: tuple[str, int, int], *, plain_epochs: int, seed: int):
    """Train and score one grid model one way; wall and process CPU seconds of training."""
    method, layers, n_in = key
    case = grid_case(data, method, n_in)
    threads = torch.get_num_threads()
    load = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    if way == "plain":
        hidden = DEFAULT_LSTM["hidden_size"]
        model = train_plain(case, layers, hidden, epochs=plain_epochs, seed=seed)
        epochs = plain_epochs
    else:
        result = train_project(case, layers)
        model, epochs = result.model, result.epochs_run
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    torch.set_num_threads(threads)
    rmse = rmse_deg(data, method, case, predict(model, case["X_test"]))
    keys = dict(way=way, methodology=method, layers=layers, inputs=n_in, epochs=epochs)
    return keys | dict(wall_s=wall, cpu_s=cpu, load_1min=load, rmse_deg=rmse)


def run_interleaved(
    data: dict, cases: list, *, plain_epochs: int, ways_run: tuple[str, ...]
) -> list[dict]:
    """Both ways model by model (alternating which goes first), so that the load of a
    shared machine falls on both alike."""
    rows, start = [], time.perf_counter()
    for i, key in enumerate(cases):
        ways = ("plain", "project") if i % 2 == 0 else ("project", "plain")
        ways = tuple(w for w in ways if w in ways_run)
        for way in ways:
            rows.append(train_one(way, data, key, plain_epochs=plain_epochs, seed=i))
            r = rows[-1]
            print(
                f"[{way}] {i + 1}/{len(cases)} {key[0]} M{key[1]} {key[2]}in: "
                f"{r['wall_s']:.1f} s ({r['cpu_s']:.1f} CPU s), {r['epochs']} epochs, "
                f"RMSE {r['rmse_deg']:.2f} deg, load {r['load_1min']:.1f}",
                flush=True,
            )
        eta = (time.perf_counter() - start) / (i + 1) * (len(cases) - i - 1)
        print(f"~{eta:.0f} s left", flush=True)
    return rows


# --- sweep of the project defaults ------------------------------------------------------------


def _sweep_configs(name: str) -> list[tuple[int, TrainConfig]]:
    base = replace(DEFAULT_TRAIN, epochs=300, patience=20, min_epochs=0)  # as run
    if name == "grid":  # step 1: size, batch, step size
        grid = itertools.product((32, 64), (0, 256, 128), (3e-3, 1e-2))
        return [(h, replace(base, batch_size=b, learning_rate=lr)) for h, b, lr in grid]
    # step 2: patience at the chosen size and batch
    grid = itertools.product((10, 20), (3e-3, 1e-2))
    return [(32, replace(base, batch_size=128, learning_rate=lr, patience=p)) for p, lr in grid]


def run_sweep(data: dict, name: str) -> list[dict]:
    """Small sweep behind DEFAULT_LSTM/DEFAULT_TRAIN (docs/training.md)."""
    cases = [("direct", 1, 6), ("direct", 2, 2), ("syn2", 2, 6), ("syn1", 3, 3)]
    configs = _sweep_configs(name)
    rows = []
    for hidden, cfg in configs:
        for method, layers, n_in in cases:
            case = grid_case(data, method, n_in)
            lstm = dict(DEFAULT_LSTM, hidden_size=hidden)
            res = train_project(case, layers, cfg, lstm)
            rmse = rmse_deg(data, method, case, predict(res.model, case["X_test"]))
            rows.append(
                dict(
                    hidden_size=hidden,
                    patience=cfg.patience,
                    batch_size=cfg.batch_size,
                    learning_rate=cfg.learning_rate,
                    methodology=method,
                    layers=layers,
                    inputs=n_in,
                    epochs_run=res.epochs_run,
                    best_epoch=res.best_epoch,
                    wall_s=res.wall_s,
                    val_loss=float(res.history["val_loss"].min()),
                    rmse_deg=rmse,
                )
            )
            print(rows[-1], flush=True)
    return rows


def _summary(rows: list[dict]) -> dict:
    table = pd.DataFrame(rows)
    return {
        "models": len(table),
        "wall_s": round(float(table["wall_s"].sum()), 2),
        "cpu_s": round(float(table["cpu_s"].sum()), 2),
        "mean_load_1min": round(float(table["load_1min"].mean()), 2),
        "mean_rmse_deg": round(float(table["rmse_deg"].mean()), 3),
        "mean_epochs": round(float(table["epochs"].mean()), 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="3 models each way, 20 plain epochs")
    parser.add_argument(
        "--sweep", choices=("grid", "patience"), help="sweep the project defaults instead"
    )
    parser.add_argument("--subject", default="S01")
    parser.add_argument("--plain-epochs", type=int, default=200, help="fixed epochs of way (a)")
    parser.add_argument(
        "--reuse-plain",
        type=Path,
        help="take way (a) from this earlier JSON (same data) and run only way (b)",
    )
    args = parser.parse_args()
    data = prepare_subject(args.subject)
    out_dir = ROOT / "results" / "bench"
    out_dir.mkdir(parents=True, exist_ok=True)
    machine = {
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "torch_default_threads": torch.get_num_threads(),
    }
    if args.sweep:
        rows = run_sweep(data, args.sweep)
        payload = {
            "benchmark": "study1_training_sweep",
            "subject": args.subject,
            "rows": rows,
            "machine": machine,
        }
        (out_dir / f"study1_training_sweep_{args.sweep}.json").write_text(
            json.dumps(payload, indent=2) + "\n"
        )
        return
    cases = _grid(args.quick)
    plain_epochs = 20 if args.quick else args.plain_epochs
    ways = ("project",) if args.reuse_plain else ("plain", "project")
    rows = run_interleaved(data, cases, plain_epochs=plain_epochs, ways_run=ways)
    if args.reuse_plain:
        earlier = json.loads(args.reuse_plain.read_text())
        rows += [r for r in earlier["models"] if r["way"] == "plain"]
    plain = [r for r in rows if r["way"] == "plain"]
    project = [r for r in rows if r["way"] == "project"]
    a, b = _summary(plain), _summary(project)
    result = {
        "benchmark": "study1_training",
        "what": f"subject {args.subject}, {len(cases)} study-1 models, same data both ways",
        "quick": args.quick,
        "plain_reused_from": (
            {"file": args.reuse_plain.name, "date": earlier["date"]} if args.reuse_plain else None
        ),
        "plain": a
        | {"how": f"DataLoader batch 64, Adam lr 1e-3, {plain_epochs} epochs, default threads"},
        "project": b
        | {
            "how": "fit_model with DEFAULT_LSTM/DEFAULT_TRAIN",
            "default_lstm": DEFAULT_LSTM,
            "default_train": asdict(DEFAULT_TRAIN),
        },
        "speedup": round(a["wall_s"] / b["wall_s"], 2),
        "speedup_cpu_s": round(a["cpu_s"] / b["cpu_s"], 2),
        "rmse_ratio_project_over_plain": round(b["mean_rmse_deg"] / a["mean_rmse_deg"], 3),
        "models": plain + project,
        "machine": machine,
        "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    name = "study1_training_quick.json" if args.quick else "study1_training.json"
    (out_dir / name).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "models"}, indent=2))


if __name__ == "__main__":
    main()
