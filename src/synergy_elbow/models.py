"""The recurrent regressors of the studies (SPEC §6-§8), in torch.

Both map a window of past frames, (batch, window, n_inputs), to the outputs at the window's
last frame, (batch, n_outputs):

- ``LSTMRegressor``: study 1's M1/M2/M3, 1-3 stacked LSTM layers with dropout in each layer.
- ``CNNLSTMRegressor``: studies 2 and 3, one 1-D convolution over time, two LSTM layers of
  256 units, a dense output.

A ``ModelSpec`` names the architecture and its sizes; it is what is saved next to the
weights, so that a model file can be rebuilt without the code that trained it.
"""

import weakref
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import torch
from torch import nn

ModelKind = Literal["lstm", "cnn_lstm"]
KINDS: tuple[str, ...] = ("lstm", "cnn_lstm")


class LSTMRegressor(nn.Module):
    """Stacked LSTM, dropout after every layer, a dense head on the last time step.

    ``nn.LSTM(dropout=p)`` drops only *between* layers, so a single-layer LSTM would get no
    dropout at all. SPEC §6 asks for dropout in each layer, so the last layer's output (at
    the last time step) goes through one more ``nn.Dropout(p)`` before the head: every layer,
    the last one included, is followed by dropout.
    """

    def __init__(
        self, n_inputs: int, n_outputs: int, *, hidden_size: int, num_layers: int, dropout: float
    ) -> None:
        super().__init__()
        self.lstm = nn.LSTM(
            n_inputs,
            hidden_size,
            num_layers=num_layers,
            batch_first=True,
            dropout=dropout if num_layers > 1 else 0.0,
        )
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(hidden_size, n_outputs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(batch, window, n_inputs) -> (batch, n_outputs)."""
        out, _ = self.lstm(x)
        return self.head(self.dropout(out[:, -1]))


class CNNLSTMRegressor(nn.Module):
    """Conv1d over time (window length kept, ReLU) -> LSTM layers -> dense output (SPEC §7).

    With an odd ``kernel_size`` the padding of ``kernel_size // 2`` keeps the window length;
    an even kernel pads one more on the left than needed and drops the extra first frame, so
    the output at step t never sees more than ``kernel_size // 2`` steps ahead either way.
    Dropout is applied as in ``LSTMRegressor`` (between and after the LSTM layers).
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        *,
        conv_channels: int,
        kernel_size: int,
        lstm_hidden: int = 256,
        lstm_layers: int = 2,
        dropout: float,
    ) -> None:
        super().__init__()
        self.conv = nn.Conv1d(n_inputs, conv_channels, kernel_size, padding=kernel_size // 2)
        self.trim = 1 if kernel_size % 2 == 0 else 0
        self.lstm = nn.LSTM(
            conv_channels,
            lstm_hidden,
            num_layers=lstm_layers,
            batch_first=True,
            dropout=dropout if lstm_layers > 1 else 0.0,
        )
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(lstm_hidden, n_outputs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(batch, window, n_inputs) -> (batch, n_outputs)."""
        z = torch.relu(self.conv(x.transpose(1, 2)))[:, :, self.trim :]
        out, _ = self.lstm(z.transpose(1, 2))
        return self.head(self.dropout(out[:, -1]))


@dataclass(frozen=True)
class ModelSpec:
    """What to build: the kind, the sizes and the hyper-parameters (all plain values).

    ``hidden_size``/``num_layers`` are used by ``"lstm"``; ``conv_channels``, ``kernel_size``,
    ``lstm_hidden`` and ``lstm_layers`` by ``"cnn_lstm"``; ``dropout`` by both.
    """

    kind: ModelKind
    n_inputs: int
    n_outputs: int
    hidden_size: int = 64
    num_layers: int = 1
    dropout: float = 0.1
    conv_channels: int = 32
    kernel_size: int = 3
    lstm_hidden: int = 256
    lstm_layers: int = 2

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"ModelSpec: kind must be one of {KINDS}, got {self.kind!r}")
        sizes = ("n_inputs", "n_outputs", "hidden_size", "num_layers", "conv_channels")
        for name in (*sizes, "kernel_size", "lstm_hidden", "lstm_layers"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"ModelSpec: {name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"ModelSpec: dropout must be in [0, 1), got {self.dropout}")

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON- and torch.save-safe)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "ModelSpec":
        """Inverse of ``to_dict``; unknown keys are an error (a file from another version)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"ModelSpec.from_dict: unknown keys {unknown}")
        return cls(**data)


SPECS: "weakref.WeakKeyDictionary[nn.Module, ModelSpec]" = weakref.WeakKeyDictionary()
"""The spec each model of ``build_model`` was built from (for counting its work, ``train.WORK``)."""


def build_model(spec: ModelSpec, *, seed: int | None = None) -> nn.Module:
    """A freshly initialised model for ``spec``; with ``seed`` the initial weights depend on
    it alone (the global torch RNG is left untouched)."""
    with torch.random.fork_rng(devices=[]):
        if seed is not None:
            torch.manual_seed(seed)
        model = _build(spec)
    SPECS[model] = spec
    return model


def _build(spec: ModelSpec) -> nn.Module:
    if spec.kind == "lstm":
        return LSTMRegressor(
            spec.n_inputs,
            spec.n_outputs,
            hidden_size=spec.hidden_size,
            num_layers=spec.num_layers,
            dropout=spec.dropout,
        )
    return CNNLSTMRegressor(
        spec.n_inputs,
        spec.n_outputs,
        conv_channels=spec.conv_channels,
        kernel_size=spec.kernel_size,
        lstm_hidden=spec.lstm_hidden,
        lstm_layers=spec.lstm_layers,
        dropout=spec.dropout,
    )


def _lstm_flops(n_in: int, hidden: int, layers: int, steps: int) -> float:
    # Per step and layer the gates are W_ih x + W_hh h: (4h x in) and (4h x h) matrix-vector
    # products, 2 FLOPs per multiply-add.
    total = 0.0
    for layer in range(layers):
        width = n_in if layer == 0 else hidden
        total += 2.0 * 4 * hidden * (width + hidden) * steps
    return total


def forward_flops(spec: ModelSpec, window: int) -> float:
    """FLOPs of one window's forward pass, from the layer shapes: the matrix products of the
    convolution, the LSTM gates and the head (2 per multiply-add); biases, activations and
    the elementwise gate arithmetic are left out (a few per cent at these sizes). A training
    step costs about three forward passes (the backward pass computes the gradients of the
    inputs and of the weights, one matrix product each)."""
    if spec.kind == "lstm":
        body = _lstm_flops(spec.n_inputs, spec.hidden_size, spec.num_layers, window)
        return body + 2.0 * spec.hidden_size * spec.n_outputs
    conv = 2.0 * spec.kernel_size * spec.n_inputs * spec.conv_channels * window
    body = _lstm_flops(spec.conv_channels, spec.lstm_hidden, spec.lstm_layers, window)
    return conv + body + 2.0 * spec.lstm_hidden * spec.n_outputs
