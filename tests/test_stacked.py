"""The stacked LSTM trainer of bench/stacked_lstm.py (a measured lever of issue #15): the
same models and the same training as the one-model trainer, one pass for many."""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from synergy_elbow.models import ModelSpec, build_model
from synergy_elbow.train import TrainConfig, make_windows, train_model

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from stacked_lstm import StackedLSTM, train_stacked  # noqa: E402

SHAPES = [(2, 1), (3, 2), (6, 2)]  # (inputs, outputs) of study 1's input sets and methods


def _models(layers: int, dropout: float = 0.1, seed: int = 0):
    return [
        build_model(
            ModelSpec("lstm", n_in, n_out, hidden_size=16, num_layers=layers, dropout=dropout),
            seed=seed + i,
        )
        for i, (n_in, n_out) in enumerate(SHAPES)
    ]


def _padded(x: torch.Tensor, width: int) -> torch.Tensor:
    return torch.nn.functional.pad(x, (0, width - x.shape[-1]))


@pytest.mark.parametrize("layers", [1, 2, 3])
def test_the_stack_computes_what_each_model_computes(layers):
    models = _models(layers)
    net = StackedLSTM(models, 6, 2).eval()
    xs = [torch.randn(7, 10, n_in) for n_in, _ in SHAPES]
    with torch.no_grad():
        out = net(torch.stack([_padded(x, 6) for x in xs]))
        for m, (model, x) in enumerate(zip(models, xs, strict=True)):
            own = model.eval()(x)
            torch.testing.assert_close(out[m, :, : own.shape[1]], own, atol=1e-5, rtol=1e-5)


def test_unstacked_weights_give_the_stacks_outputs():
    models = _models(2)
    net = StackedLSTM(models, 6, 2).eval()
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.1 * torch.randn_like(p))
    xs = [torch.randn(5, 10, n_in) for n_in, _ in SHAPES]
    for m, model in enumerate(models):
        net.unstack(m, model)
    with torch.no_grad():
        out = net(torch.stack([_padded(x, 6) for x in xs]))
        for m, (model, x) in enumerate(zip(models, xs, strict=True)):
            own = model.eval()(x)
            torch.testing.assert_close(out[m, :, : own.shape[1]], own, atol=1e-5, rtol=1e-5)


def _data(seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 6, 240)
    seqs = [np.column_stack([np.sin(t + k), np.cos(2 * t + k), t / 6]) for k in range(3)]
    xs, ys, index = [], [], None
    for n_in, n_out in SHAPES:
        inputs = [
            np.column_stack([s] * 2)[:, :n_in] + 0.01 * rng.normal(size=(240, n_in)) for s in seqs
        ]
        outputs = [np.column_stack([s[:, 0] * s[:, 1], s[:, 2]])[:, :n_out] for s in seqs]
        x, y, index = make_windows(inputs, outputs, window=10)
        xs.append(x)
        ys.append(y)
    return xs, ys, index


def test_without_dropout_the_stack_trains_each_model_as_the_one_model_trainer():
    xs, ys, index = _data()
    cfg = TrainConfig(
        epochs=12,
        batch_size=64,
        learning_rate=3e-3,
        patience=3,
        min_epochs=4,
        min_delta=1e-5,
        val_fraction=0.2,
        val_block=40,
        seed=11,
        precision="fp32",  # the stacked trainer is fp32; auto would be bf16 on AMX
    )
    alone = [
        train_model(model, x, y, cfg, index=index)
        for model, x, y in zip(_models(2, dropout=0.0), xs, ys, strict=True)
    ]
    stacked = train_stacked(_models(2, dropout=0.0), xs, ys, [cfg] * 3, index=index, split_seed=11)
    for one, many, x in zip(alone, stacked, xs, strict=True):
        assert many.best_epoch == one.best_epoch and many.epochs_run == one.epochs_run
        np.testing.assert_allclose(many.history["train_loss"], one.history["train_loss"], rtol=1e-3)
        np.testing.assert_allclose(many.history["val_loss"], one.history["val_loss"], rtol=1e-3)
        with torch.no_grad():
            xt = torch.from_numpy(x[:50])
            torch.testing.assert_close(many.model(xt), one.model(xt), atol=1e-4, rtol=1e-3)


def test_each_model_stops_on_its_own_and_keeps_its_best_weights():
    xs, ys, index = _data(1)
    cfg = TrainConfig(
        epochs=60,
        batch_size=64,
        learning_rate=3e-3,
        patience=3,
        min_epochs=2,
        min_delta=1e-5,
        val_fraction=0.2,
        val_block=40,
        seed=0,
    )
    cfgs = [replace(cfg, seed=s) for s in (1, 2, 3)]
    results = train_stacked(_models(1), xs, ys, cfgs, index=index, split_seed=5)
    for r in results:
        h = r.history
        assert r.epochs_run == len(h) and h["epoch"].tolist() == list(range(1, len(h) + 1))
        assert r.best_epoch == int(h.loc[h["val_loss"].idxmin(), "epoch"]) or r.epochs_run == 60
        if r.epochs_run < 60:
            assert r.epochs_run - r.best_epoch == cfg.patience


def test_models_that_differ_beyond_their_seeds_are_refused():
    xs, ys, index = _data()
    cfg = TrainConfig(epochs=3, seed=0)
    with pytest.raises(ValueError, match="differ"):
        train_stacked(
            _models(1),
            xs,
            ys,
            [cfg, cfg, replace(cfg, learning_rate=0.1)],
            index=index,
            split_seed=0,
        )
