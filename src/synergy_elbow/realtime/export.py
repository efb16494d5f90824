"""A self-contained real-time model file: degrees in, elbow degrees out (docs/realtime.md).

The exported TorchScript module wraps a trained regressor with everything that is otherwise
kept beside it:

1. input scaling, ``x = (deg - center) / half_range`` per input column (float64, then
   float32 for the network, as the offline pipeline does);
2. the network on the (batch, window, n_inputs) window;
3. the output map: a synergy reconstruction ``C @ W.T + mean`` (scaled units), the elbow rows
   picked, then the inverse scaling ``* half_range + center``. All three are affine, so they
   are folded into one float64 map ``y @ A.T + b``; a direct model (scaled elbow angles out)
   is the special case ``W = I``, ``mean = 0``.

The metadata (columns, outputs, window, spec, provenance) rides along as the extra file
``realtime.json`` inside the TorchScript archive.

The model file written by ``train.save_model`` must carry in its ``extra``: ``columns``
(input columns), ``feature_scaling`` (a dict of lists with ``column``, ``center_deg``,
``half_range_deg`` for every input and output DOF), optionally ``window`` (default 10),
and either ``synergies`` (``dofs``, ``W`` dofs x k, ``mean`` dofs; scaled units) when the
network predicts activations or ``outputs`` (default ``["el_x", "el_y"]``) when it predicts
scaled angles. ``synergy_elbow.train.realtime_extra`` (the model-file format lives with the
trainer) builds that dict.
"""

import json
import os
import warnings
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from numpy.typing import ArrayLike
from torch import nn

from synergy_elbow.angles import ELBOW
from synergy_elbow.models import ModelSpec
from synergy_elbow.train import WINDOW, load_model, save_model

META_FILE = "realtime.json"
EXPORT_FORMAT = 1


class RealtimeModel(nn.Module):
    """Window of angles (deg) -> elbow angles (deg): scaling, network, affine output map."""

    def __init__(
        self,
        net: nn.Module,
        in_center: torch.Tensor,
        in_half: torch.Tensor,
        out_matrix: torch.Tensor,
        out_offset: torch.Tensor,
    ) -> None:
        super().__init__()
        self.net = net
        self.register_buffer("in_center", in_center.to(torch.float64))
        self.register_buffer("in_half", in_half.to(torch.float64))
        self.register_buffer("out_matrix", out_matrix.to(torch.float64))
        self.register_buffer("out_offset", out_offset.to(torch.float64))

    def forward(self, x_deg: torch.Tensor) -> torch.Tensor:
        """(batch, window, n_inputs) degrees -> (batch, n_elbow) float64 degrees."""
        x = ((x_deg.to(torch.float64) - self.in_center) / self.in_half).to(torch.float32)
        y = self.net(x).to(torch.float64)
        return y @ self.out_matrix.t() + self.out_offset


@dataclass(frozen=True)
class OutputMap:
    """How network outputs become degrees: ``deg = y @ matrix.T + offset``."""

    matrix: np.ndarray
    """(n_elbow, n_net_outputs)."""
    offset: np.ndarray
    """(n_elbow,)."""


def output_map(
    scaling: pd.DataFrame,
    *,
    synergy_dofs: Sequence[str] | None = None,
    synergy_W: ArrayLike | None = None,
    synergy_mean: ArrayLike | None = None,
    outputs: Sequence[str] = ELBOW,
    elbow: Sequence[str] = ELBOW,
) -> OutputMap:
    """The affine output map of a synergy model (``synergy_*`` given) or a direct model whose
    network outputs are the scaled ``outputs`` columns."""
    lookup = scaling.set_index("column")
    center = lookup.loc[list(elbow), "center_deg"].to_numpy(float)
    half = lookup.loc[list(elbow), "half_range_deg"].to_numpy(float)
    if synergy_W is None:
        dofs, W = list(outputs), np.eye(len(outputs))
        mean = np.zeros(len(outputs))
    else:
        dofs = list(synergy_dofs or [])
        W = np.asarray(synergy_W, float)
        mean = np.asarray(synergy_mean if synergy_mean is not None else np.zeros(len(dofs)), float)
        if W.ndim != 2 or W.shape[0] != len(dofs) or mean.shape != (len(dofs),):
            raise ValueError(f"output_map: W {W.shape} and mean {mean.shape} for {len(dofs)} dofs")
    missing = [c for c in elbow if c not in dofs]
    if missing:
        raise ValueError(f"output_map: outputs/synergy dofs {dofs} lack {missing}")
    rows = [dofs.index(c) for c in elbow]
    return OutputMap(half[:, None] * W[rows], half * mean[rows] + center)


def _scaling_arrays(scaling: pd.DataFrame, columns: Sequence[str]) -> tuple[np.ndarray, ...]:
    lookup = scaling.set_index("column")
    missing = [c for c in columns if c not in lookup.index]
    if missing:
        raise ValueError(f"feature_scaling has no entry for input columns {missing}")
    half = lookup.loc[list(columns), "half_range_deg"].to_numpy(float)
    if np.any(half <= 0):
        raise ValueError("feature_scaling: half_range_deg must be > 0")
    return lookup.loc[list(columns), "center_deg"].to_numpy(float), half


def build_realtime_module(
    net: nn.Module, *, columns: Sequence[str], scaling: pd.DataFrame, out: OutputMap
) -> RealtimeModel:
    """Wrap a trained ``net`` (eval mode) with input scaling and the output map."""
    center, half = _scaling_arrays(scaling, columns)
    module = RealtimeModel(
        net.eval(),
        torch.tensor(center, dtype=torch.float64),
        torch.tensor(half, dtype=torch.float64),
        torch.tensor(np.asarray(out.matrix, float), dtype=torch.float64),
        torch.tensor(np.asarray(out.offset, float), dtype=torch.float64),
    )
    return module.eval()


def _output_map_of(extra: Mapping[str, Any], scaling: pd.DataFrame) -> OutputMap:
    syn = extra.get("synergies")
    if syn is None:
        return output_map(scaling, outputs=extra.get("outputs", list(ELBOW)))
    return output_map(
        scaling, synergy_dofs=syn["dofs"], synergy_W=syn["W"], synergy_mean=syn.get("mean")
    )


def save_realtime_source(
    path: str | os.PathLike, net: nn.Module, spec: ModelSpec, extra: Mapping[str, Any]
) -> None:
    """``save_model`` with the extra checked for what the export needs (tests, tools)."""
    missing = [k for k in ("columns", "feature_scaling") if k not in extra]
    if missing:
        raise ValueError(f"save_realtime_source: extra lacks {missing}")
    save_model(path, net, spec, dict(extra))


def quantize_int8(net: nn.Module) -> nn.Module:
    """Dynamic int8 quantisation of the LSTM and dense layers (weights int8, activations
    quantised per call): about 4x less time per frame here, at a small loss of accuracy that
    must be checked on the trained model (docs/realtime.md). ``torch.ao.quantization`` is
    deprecated in favour of ``torchao`` (not installed); its warnings are silenced here."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*quantiz")
        return torch.ao.quantization.quantize_dynamic(
            net.eval(), {nn.LSTM, nn.Linear}, dtype=torch.qint8
        )


class EnsembleModel(nn.Module):
    """K exported models of one input set: ``forward`` the mean elbow angles (deg),
    ``members`` every member's (batch, K, n_elbow), from which the service takes the spread."""

    def __init__(self, nets: Sequence[RealtimeModel]) -> None:
        super().__init__()
        self.nets = nn.ModuleList(nets)

    @torch.jit.export
    def members(self, x_deg: torch.Tensor) -> torch.Tensor:
        outs: list[torch.Tensor] = []
        for net in self.nets:
            outs.append(net(x_deg))
        return torch.stack(outs, dim=1)

    def forward(self, x_deg: torch.Tensor) -> torch.Tensor:
        return self.members(x_deg).mean(dim=1)


def _realtime_of(model_path: str | os.PathLike, quantize: bool) -> tuple[RealtimeModel, dict]:
    net, spec, extra = load_model(model_path)
    if quantize:
        net = quantize_int8(net)
    missing = [k for k in ("columns", "feature_scaling") if k not in extra]
    if missing:
        raise ValueError(f"export_torchscript: {model_path}: extra lacks {missing}")
    scaling = pd.DataFrame(extra["feature_scaling"])
    columns = list(extra["columns"])
    module = build_realtime_module(
        net, columns=columns, scaling=scaling, out=_output_map_of(extra, scaling)
    )
    meta = {
        "format": EXPORT_FORMAT,
        "columns": columns,
        "outputs": list(ELBOW),
        "window": int(extra.get("window", WINDOW)),
        "spec": spec.to_dict(),
        "source": str(model_path),
        "synergy": "synergies" in extra,
        "quantized": "int8-dynamic" if quantize else None,
        "trained_on": str(extra.get("input_filter", "zero_phase")),
        "members": 1,
    }
    return module, meta


def export_torchscript(
    model_path: str | os.PathLike,
    out_path: str | os.PathLike,
    *,
    quantize: bool = False,
    live: Mapping[str, Any] | None = None,
) -> dict:
    """Export a ``save_model`` file to a self-contained TorchScript file; returns its metadata.

    The module is scripted (``torch.jit.script``); the metadata goes into ``realtime.json``
    inside the archive. Written atomically (temporary file + ``os.replace``). ``quantize``:
    int8 dynamic quantisation (:func:`quantize_int8`); off by default, so that the export
    predicts what the offline evaluation scored. ``live``: the live path's rules stored with
    the model (``live.LiveRules`` fields: the filter design, range of motion, unsure
    threshold), which the service applies unless told otherwise.
    """
    module, meta = _realtime_of(model_path, quantize)
    meta["live"] = dict(live or {})
    save_scripted(module, out_path, meta)
    return meta


def export_ensemble(
    model_paths: Sequence[str | os.PathLike],
    out_path: str | os.PathLike,
    *,
    quantize: bool = False,
    live: Mapping[str, Any] | None = None,
) -> dict:
    """Export K model files of the same inputs and window as one :class:`EnsembleModel`."""
    if len(model_paths) < 2:
        raise ValueError("export_ensemble: needs at least 2 model files")
    parts = [_realtime_of(p, quantize) for p in model_paths]
    first = parts[0][1]
    for path, (_, meta) in zip(model_paths, parts, strict=True):
        if (meta["columns"], meta["window"]) != (first["columns"], first["window"]):
            raise ValueError(f"export_ensemble: {path} has other columns or window than the first")
    meta = {**first, "source": [str(p) for p in model_paths], "members": len(parts)}
    meta["live"] = dict(live or {})
    save_scripted(EnsembleModel([m for m, _ in parts]), out_path, meta)
    return meta


@contextmanager
def _no_jit_deprecation() -> Iterator[None]:
    """torch 2.10+ flags ``torch.jit`` as deprecated (in favour of ``torch.export``); it is
    still the supported way to ship a self-contained CPU module (docs/realtime.md)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, message=".*torch.jit")
        yield


def save_scripted(module: nn.Module, out_path: str | os.PathLike, meta: Mapping) -> None:
    """Script ``module`` and write it with ``meta`` as ``realtime.json``, atomically."""
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    try:
        with _no_jit_deprecation():
            scripted = torch.jit.script(module.eval())
            torch.jit.save(scripted, str(tmp), _extra_files={META_FILE: json.dumps(dict(meta))})
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)


def load_realtime(path: str | os.PathLike) -> tuple[torch.jit.ScriptModule, dict]:
    """The exported module (eval mode, CPU) and its metadata."""
    files = {META_FILE: ""}
    if not Path(path).is_file():
        raise ValueError(f"load_realtime: {path}: no such file (expected an exported model)")
    try:
        with _no_jit_deprecation():
            module = torch.jit.load(str(path), map_location="cpu", _extra_files=files)
        meta = json.loads(files[META_FILE])
    except (RuntimeError, json.JSONDecodeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ValueError(f"load_realtime: {path}: not an exported model ({first})") from None
    if meta.get("format") != EXPORT_FORMAT:
        raise ValueError(f"load_realtime: {path}: unknown export format {meta.get('format')}")
    module.eval()
    return module, meta
