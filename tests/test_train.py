"""The trainer: windows, the blocked split, training, determinism, early stopping, files."""

import functools
from dataclasses import replace

import numpy as np
import pytest
import torch

from synergy_elbow.models import ModelSpec, build_model
from synergy_elbow.train import (
    TrainConfig,
    blocked_split,
    fit_model,
    load_model,
    make_windows,
    predict,
    progress_logger,
    save_model,
    train_model,
)

SPEC = ModelSpec("lstm", 2, 1, hidden_size=8, num_layers=1, dropout=0.1)


def _data(n_seq: int = 3, length: int = 120, seed: int = 0):
    rng = np.random.default_rng(seed)
    xs = [np.cumsum(rng.normal(size=(length, 2)), axis=0) * 0.1 for _ in range(n_seq)]
    ys = [np.tanh(x[:, :1] - 0.5 * x[:, 1:]) for x in xs]
    return make_windows(xs, ys, window=10)


def _flat_params(model: torch.nn.Module) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in model.state_dict().values()])


# --- windows -----------------------------------------------------------------------------------


def test_make_windows_pads_with_first_frame_and_ends_at_t():
    x = np.arange(12, dtype=float).reshape(6, 2)
    X, Y, index = make_windows([x], [x[:, 0]], window=4)
    assert X.shape == (6, 4, 2) and Y.shape == (6, 1) and X.dtype == np.float32
    np.testing.assert_array_equal(X[0], np.repeat(x[:1], 4, axis=0))
    np.testing.assert_array_equal(X[1, :, 0], [0, 0, 0, 2])
    np.testing.assert_array_equal(X[5], x[2:6])
    np.testing.assert_array_equal(Y[:, 0], x[:, 0])
    np.testing.assert_array_equal(index, np.column_stack([np.zeros(6), np.arange(6)]))


def test_make_windows_never_cross_sequences():
    a, b = np.zeros((5, 1)), np.ones((7, 1))
    X, Y, index = make_windows([a, b], None, window=10)
    assert Y is None and X.shape == (12, 10, 1)
    assert np.all(X[index[:, 0] == 0] == 0) and np.all(X[index[:, 0] == 1] == 1)
    np.testing.assert_array_equal(index[5:], np.column_stack([np.ones(7), np.arange(7)]))


def test_make_windows_rejects_mismatched_lengths():
    with pytest.raises(ValueError, match="frames"):
        make_windows([np.zeros((5, 2))], [np.zeros(4)])


# --- blocked split ------------------------------------------------------------------------------


def test_blocked_split_has_no_window_in_both_sets():
    _, _, index = _data(n_seq=4, length=200)
    window = 10
    train, val = blocked_split(index, window=window, val_fraction=0.25, val_block=50, seed=3)
    assert len(val) > 0 and len(train) > 0 and not set(train) & set(val)
    frames = lambda rows: {  # noqa: E731
        (s, f) for s, t in index[rows] for f in range(max(t - window + 1, 0), t + 1)
    }
    assert not frames(train) & frames(val)
    again = blocked_split(index, window=window, val_fraction=0.25, val_block=50, seed=3)
    np.testing.assert_array_equal(again[1], val)


def test_blocked_split_gives_validation_at_least_one_block():
    index = np.column_stack([np.zeros(100, dtype=int), np.arange(100)])
    _, val = blocked_split(index, window=5, val_fraction=0.01, val_block=20, seed=0)
    assert 0 < len(val) <= 20


# --- training -----------------------------------------------------------------------------------


def test_two_epochs_decrease_the_loss():
    X, Y, index = _data()
    cfg = TrainConfig(epochs=2, batch_size=0, learning_rate=1e-2, val_fraction=0.0, seed=1)
    result = fit_model(SPEC, X, Y, cfg)
    assert result.epochs_run == 2
    assert result.history["train_loss"].iloc[1] < result.history["train_loss"].iloc[0]


def test_same_seed_same_weights_other_seed_differs():
    X, Y, index = _data()
    cfg = TrainConfig(epochs=5, batch_size=64, learning_rate=1e-2, seed=7)
    a = fit_model(SPEC, X, Y, cfg, index=index)
    b = fit_model(SPEC, X, Y, cfg, index=index)
    c = fit_model(SPEC, X, Y, TrainConfig(epochs=5, batch_size=64, learning_rate=1e-2, seed=8))
    assert torch.equal(_flat_params(a.model), _flat_params(b.model))
    np.testing.assert_array_equal(predict(a.model, X), predict(b.model, X))
    assert not torch.equal(_flat_params(a.model), _flat_params(c.model))


def test_early_stopping_stops_and_restores_best_weights():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(300, 10, 2)).astype(np.float32)
    Y = rng.normal(size=(300, 1)).astype(np.float32)  # noise: validation soon stops improving
    cfg = TrainConfig(
        epochs=300, batch_size=0, learning_rate=3e-2, patience=5, min_epochs=0, val_block=30
    )
    result = fit_model(ModelSpec("lstm", 2, 1, hidden_size=16), X, Y, cfg)
    assert result.epochs_run < cfg.epochs
    assert result.epochs_run - result.best_epoch == cfg.patience
    index = np.column_stack([np.zeros(300, dtype=int), np.arange(300)])
    _, val = blocked_split(index, window=10, val_fraction=0.2, val_block=30, seed=cfg.seed)
    val_loss = float(np.mean((predict(result.model, X[val]) - Y[val]) ** 2))
    assert val_loss == pytest.approx(result.history["val_loss"].min(), rel=1e-5)
    assert val_loss == pytest.approx(result.history["val_loss"].iloc[result.best_epoch - 1])


def test_no_early_stop_before_min_epochs():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 10, 2)).astype(np.float32)
    Y = rng.normal(size=(200, 1)).astype(np.float32)
    cfg = TrainConfig(epochs=100, batch_size=0, learning_rate=3e-2, patience=2, min_epochs=25)
    result = fit_model(ModelSpec("lstm", 2, 1, hidden_size=8), X, Y, cfg)
    assert 25 <= result.epochs_run < 100


def test_progress_callback_and_threads_restored():
    X, Y, index = _data(n_seq=1)
    calls = []
    threads = torch.get_num_threads()
    cfg = TrainConfig(epochs=6, progress_every=2, patience=50, threads=1)
    train_model(
        build_model(SPEC, seed=0), X, Y, cfg, index=index, progress=lambda *a: calls.append(a)
    )
    assert [c[0] for c in calls] == [2, 4, 6]
    assert all(np.isfinite(c[1]) and np.isfinite(c[2]) for c in calls)
    assert torch.get_num_threads() == threads


def test_progress_logger_reports_time_left():
    lines: list[str] = []
    report = progress_logger("M1", TrainConfig(epochs=10), log=lines.append)
    report(5, 0.5, 0.25)
    assert lines[0].startswith("M1: epoch 5/10, train 0.50000, val 0.25000") and "left" in lines[0]


def test_tiny_lstm_learns_a_lagged_input():
    rng = np.random.default_rng(1)
    x = np.convolve(rng.normal(size=700), np.ones(8) / 8, mode="same")[:, None] * 2
    y = np.roll(x, 3, axis=0)
    X, Y, index = make_windows([x[3:]], [y[3:]], window=10)
    cfg = TrainConfig(epochs=400, batch_size=128, learning_rate=1e-2, patience=40, seed=0)
    spec = ModelSpec("lstm", 1, 1, hidden_size=16, dropout=0.0)
    result = fit_model(spec, X, Y, cfg, index=index)
    mse = float(np.mean((predict(result.model, X) - Y) ** 2))
    assert mse < 0.02 * float(np.var(Y))


# --- files ---------------------------------------------------------------------------------------


def test_save_load_round_trip_predicts_identically(tmp_path):
    X, Y, index = _data(n_seq=1)
    result = fit_model(SPEC, X, Y, TrainConfig(epochs=3), index=index)
    path = tmp_path / "sub" / "m.pt"
    save_model(path, result.model, SPEC, {"inputs": ["sh_y", "sh_z"], "rmse_deg": 1.5})
    model, spec, extra = load_model(path)
    assert spec == SPEC and extra == {"inputs": ["sh_y", "sh_z"], "rmse_deg": 1.5}
    np.testing.assert_array_equal(predict(model, X), predict(result.model, X))
    assert [p.name for p in path.parent.iterdir()] == ["m.pt"]  # no temporary left behind


def test_train_model_rejects_nan():
    X, Y, _ = _data(n_seq=1)
    X[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fit_model(SPEC, X, Y, TrainConfig(epochs=1))


# --- precision ----------------------------------------------------------------------------


def test_auto_precision_is_bf16_only_where_the_cpu_has_amx(tmp_path, monkeypatch):
    from synergy_elbow import train

    for flags, expected in (("fpu avx2 avx512f amx_tile amx_bf16", "bf16"), ("fpu avx2", "fp32")):
        info = tmp_path / "cpuinfo"
        info.write_text(f"processor\t: 0\nflags\t\t: {flags}\n")
        real = train.cpu_has_amx
        monkeypatch.setattr(train, "cpu_has_amx", lambda info=info, real=real: real(str(info)))
        assert train.resolve_precision("auto") == expected
        monkeypatch.undo()
    assert train.resolve_precision("fp32") == "fp32"
    with pytest.raises(ValueError, match="precision"):
        train.resolve_precision("fp16")


@pytest.mark.parametrize(
    "flags, ok",
    [("fpu avx2", False), ("avx2 avx512f avx512_bf16", True), ("amx_bf16", True)],
)
def test_explicit_bf16_on_a_cpu_without_it_is_a_clear_error(tmp_path, monkeypatch, flags, ok):
    from synergy_elbow import train

    info = tmp_path / "cpuinfo"
    info.write_text(f"processor\t: 0\nflags\t\t: {flags}\n")
    monkeypatch.setattr(train, "cpu_has_bf16", functools.partial(train.cpu_has_bf16, str(info)))
    if ok:
        assert train.resolve_precision("bf16") == "bf16"
    else:
        with pytest.raises(ValueError, match="needs a CPU with native bf16"):
            train.resolve_precision("bf16")


@pytest.mark.skipif(
    not __import__("synergy_elbow.train").train.cpu_has_bf16(),
    reason="bf16 training needs a CPU with native bf16 (avx512_bf16 or amx_bf16)",
)
@pytest.mark.parametrize("kind", ["lstm", "cnn_lstm"])
def test_bf16_training_learns_as_well_as_fp32(kind):
    rng = np.random.default_rng(1)
    x = np.convolve(rng.normal(size=900), np.ones(8) / 8, mode="same")[:, None] * 2
    y = np.roll(x, 3, axis=0)
    X, Y, index = make_windows([x[3:]], [y[3:]], window=10)
    spec = ModelSpec(kind, 1, 1, hidden_size=16, lstm_hidden=16, conv_channels=8, dropout=0.0)
    errors = {}
    for precision in ("fp32", "bf16"):
        cfg = TrainConfig(
            epochs=150, batch_size=128, learning_rate=1e-2, patience=30, seed=0,
            precision=precision,
        )  # fmt: skip
        result = fit_model(spec, X, Y, cfg, index=index)
        assert next(result.model.parameters()).dtype == torch.float32  # fp32 weights
        errors[precision] = float(np.mean((predict(result.model, X) - Y) ** 2))
    assert errors["bf16"] < 0.03 * float(np.var(Y))
    assert errors["bf16"] < 2 * errors["fp32"] + 1e-3 * float(np.var(Y))


# --- the Adam kernel ---------------------------------------------------------------------------


def test_fused_adam_takes_the_same_steps_as_the_per_tensor_loop(monkeypatch):
    """Same data, seed and epochs (no early stop): the fused kernel and the per-tensor loop
    end at the same weights up to float rounding."""
    X, Y, index = _data()
    cfg = TrainConfig(epochs=12, min_epochs=12, batch_size=32, seed=3, precision="fp32")
    made = []
    adam = torch.optim.Adam

    def recording_adam(*args, **kwargs):
        made.append(adam(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(torch.optim, "Adam", recording_adam)
    weights = {}
    for fused in (True, False):
        result = fit_model(SPEC, X, Y, replace(cfg, fused_adam=fused), index=index)
        weights[fused] = _flat_params(result.model)
        assert bool(made[-1].defaults["fused"]) is fused
    torch.testing.assert_close(weights[True], weights[False], rtol=1e-4, atol=1e-5)
    assert not torch.equal(weights[True], _flat_params(build_model(SPEC)))  # it trained
