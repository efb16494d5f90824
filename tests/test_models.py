"""Smoke tests of the torch models: shapes, dropout placement, specs."""

import pytest
import torch

from synergy_elbow.models import CNNLSTMRegressor, LSTMRegressor, ModelSpec, build_model


@pytest.mark.parametrize("layers", [1, 2, 3])
def test_lstm_forward_shape(layers):
    model = LSTMRegressor(6, 2, hidden_size=8, num_layers=layers, dropout=0.1)
    assert model(torch.randn(5, 10, 6)).shape == (5, 2)


@pytest.mark.parametrize("kernel", [3, 4])
def test_cnn_lstm_forward_shape_and_window_kept(kernel):
    model = CNNLSTMRegressor(3, 2, conv_channels=4, kernel_size=kernel, lstm_hidden=8, dropout=0.1)
    x = torch.randn(7, 10, 3)
    z = torch.relu(model.conv(x.transpose(1, 2)))[:, :, model.trim :]
    assert z.shape == (7, 4, 10)
    assert model(x).shape == (7, 2)


def test_cnn_lstm_defaults_follow_spec():
    model = CNNLSTMRegressor(3, 2, conv_channels=4, kernel_size=3, dropout=0.1)
    assert model.lstm.hidden_size == 256 and model.lstm.num_layers == 2


def test_single_layer_lstm_still_has_dropout():
    model = LSTMRegressor(2, 1, hidden_size=16, num_layers=1, dropout=0.5)
    x = torch.randn(4, 10, 2)
    model.train()
    torch.manual_seed(0)
    a = model(x)
    b = model(x)
    assert not torch.equal(a, b)
    model.eval()
    assert torch.equal(model(x), model(x))


def test_spec_round_trip_and_build():
    spec = ModelSpec("lstm", 4, 1, hidden_size=8, num_layers=2)
    assert ModelSpec.from_dict(spec.to_dict()) == spec
    model = build_model(spec, seed=1)
    assert isinstance(model, LSTMRegressor) and model.lstm.num_layers == 2
    cnn = build_model(ModelSpec("cnn_lstm", 3, 2, conv_channels=4, lstm_hidden=8))
    assert isinstance(cnn, CNNLSTMRegressor)


def test_build_seeded_and_leaves_global_rng_alone():
    spec = ModelSpec("lstm", 3, 2, hidden_size=8)
    torch.manual_seed(123)
    before = torch.rand(1)
    torch.manual_seed(123)
    a, b, c = build_model(spec, seed=5), build_model(spec, seed=5), build_model(spec, seed=6)
    assert torch.equal(torch.rand(1), before)
    pa, pb, pc = (torch.cat([p.flatten() for p in m.parameters()]) for m in (a, b, c))
    assert torch.equal(pa, pb) and not torch.equal(pa, pc)


@pytest.mark.parametrize(
    "bad", [dict(kind="gru"), dict(num_layers=0), dict(dropout=1.0), dict(n_inputs=0)]
)
def test_spec_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        ModelSpec(**({"kind": "lstm", "n_inputs": 2, "n_outputs": 1} | bad))


def test_from_dict_rejects_unknown_keys():
    with pytest.raises(ValueError, match="unknown"):
        ModelSpec.from_dict({"kind": "lstm", "n_inputs": 2, "n_outputs": 1, "units": 3})


def _unrolled_lstm_flops(lstm: torch.nn.LSTM, x: torch.Tensor) -> int:
    """The FLOPs torch's counter finds in the same LSTM written as per-step matrix products."""
    from torch.utils.flop_counter import FlopCounterMode

    with FlopCounterMode(display=False) as counter:
        inp = x
        for layer in range(lstm.num_layers):
            w_ih, w_hh = getattr(lstm, f"weight_ih_l{layer}"), getattr(lstm, f"weight_hh_l{layer}")
            h = torch.zeros(x.shape[0], lstm.hidden_size)
            c = torch.zeros_like(h)
            outs = []
            for t in range(inp.shape[1]):
                i, f, g, o = (inp[:, t] @ w_ih.T + h @ w_hh.T).chunk(4, dim=1)
                c = f.sigmoid() * c + i.sigmoid() * g.tanh()
                h = o.sigmoid() * c.tanh()
                outs.append(h)
            inp = torch.stack(outs, dim=1)
    return counter.get_total_flops()


@pytest.mark.parametrize(
    "spec",
    [
        ModelSpec("lstm", 3, 2, hidden_size=32, num_layers=2),
        ModelSpec("lstm", 6, 2, hidden_size=32, num_layers=3),
        ModelSpec("cnn_lstm", 12, 2, conv_channels=32, kernel_size=3, lstm_hidden=64),
    ],
)
def test_forward_flops_match_torchs_counter(spec):
    from torch.utils.flop_counter import FlopCounterMode

    from synergy_elbow.models import forward_flops

    model, batch = build_model(spec, seed=0), 5
    x = torch.randn(batch, 10, spec.n_inputs)
    with FlopCounterMode(display=False) as counter:  # counts convolutions and linears, not LSTMs
        model(x)
    seq = x
    if spec.kind == "cnn_lstm":
        seq = torch.relu(model.conv(x.transpose(1, 2))).transpose(1, 2)
    expected = counter.get_total_flops() + _unrolled_lstm_flops(model.lstm, seq)
    assert forward_flops(spec, 10) * batch == expected
