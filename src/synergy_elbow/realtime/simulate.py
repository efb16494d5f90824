"""A recording run through the live path exactly as the service runs it, without sockets.

Every frame ``i`` of a recording is formatted as the replay tool sends it (``seq = i``,
``t = i / rate_hz``, ``repr`` precision, ``nan`` for a missing value), parsed by
``protocol.parse_frame`` and decided by the service's ``FrameHandler`` (causal filter,
10-frame window, bad-frame rules, clamping, the ensemble spread). The only difference is
when the network runs: a first pass of the handler records every window it would predict
on, one batched call of the exported module predicts them all, and a second pass of the
same handler answers from those outputs (checking that each window is the one recorded,
and predicting directly where it is not). The service's answers equal these to 1e-4°
(tests/test_live.py, on loopback).
"""

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
import torch
from numpy.typing import NDArray

from synergy_elbow.angles import ELBOW
from synergy_elbow.realtime.live import LiveRules
from synergy_elbow.realtime.predictor import (
    Decision,
    FrameHandler,
    Predictor,
    ensemble_stats,
    goal_indices,
    run_module,
)
from synergy_elbow.realtime.protocol import FrameError, format_frame, parse_frame

FloatArray = NDArray[np.float64]
BATCH = 4096
"""Windows per call of the module in the batched pass."""


class _Recorder(Predictor):
    """Records every window it is asked to predict on, and the frame it came with (answers
    zeros)."""

    def __init__(self, n_inputs: int, window: int, goal: tuple[int, ...] = ()) -> None:
        super().__init__(None, n_inputs=n_inputs, window=window, goal=goal)
        self.windows: list[FloatArray] = []
        self.frames: list[int] = []
        self.current = -1

    def predict(self) -> tuple[FloatArray, FloatArray]:
        self.windows.append(self._win.copy())
        self.frames.append(self.current)
        return super().predict()


class _Replayer(Predictor):
    """Answers from outputs predicted in one batch for the recorded windows (NaN rows:
    not computed, answered as zeros so that the frame rules run as in the first pass)."""

    def __init__(self, module, *, n_inputs, window, members, windows, outputs, goal=()) -> None:
        super().__init__(module, n_inputs=n_inputs, window=window, members=members, goal=goal)
        self._windows, self._outputs, self._i = windows, outputs, 0
        self.skipped: list[int] = []
        self.current = -1

    def predict(self) -> tuple[FloatArray, FloatArray]:
        i, self._i = self._i, self._i + 1
        if i < len(self._windows) and np.array_equal(self._win, self._windows[i]):
            if np.isnan(self._outputs[i]).all():
                self.skipped.append(self.current)
                return np.zeros(2), np.zeros(2)
            return ensemble_stats(self._outputs[i])
        return super().predict()


def datagrams(frames: FloatArray, *, rate_hz: float) -> list[bytes]:
    """The replay tool's datagrams of a recording (frames x inputs, deg)."""
    return [format_frame(i, i / rate_hz, row) for i, row in enumerate(np.asarray(frames, float))]


def _decide_all(handler: FrameHandler, packets: Sequence[bytes], n_inputs: int) -> list[Decision]:
    out = []
    for i, data in enumerate(packets):
        handler.predictor.current = i  # type: ignore[attr-defined]
        try:
            out.append(handler.frame(parse_frame(data, n_inputs)))
        except FrameError as err:
            out.append(handler.error(err))
    return out


def _batched(
    module, windows: list[FloatArray], members: int, keep: NDArray[np.bool_]
) -> FloatArray:
    """Outputs (windows, members, 2) of the kept windows; NaN for the others."""
    out = np.full((len(windows), members, 2), np.nan)
    index = np.flatnonzero(keep)
    if index.size == 0:
        return out
    stacked = np.stack([windows[k] for k in index])
    parts = [
        run_module(module, torch.from_numpy(stacked[a : a + BATCH]), members=members)
        for a in range(0, len(stacked), BATCH)
    ]
    out[index] = np.concatenate(parts)
    return out


def _needed_windows(recorder: _Recorder, first: Sequence[Decision], needed) -> NDArray:
    """Windows whose output an answer at a ``needed`` frame uses: the frame's own, or for
    a held answer the last window predicted before it (all when ``needed`` is None)."""
    frames = np.asarray(recorder.frames, dtype=np.int64)
    if needed is None:
        return np.ones(len(frames), dtype=bool)
    keep = np.isin(frames, np.flatnonzero(needed))
    held = [i for i in np.flatnonzero(needed) if first[i].sent == "held"]
    source = np.searchsorted(frames, held, side="left") - 1
    keep[source[source >= 0]] = True
    return keep


def _table(decisions: Sequence[Decision], columns: Sequence[str], rate_hz: float) -> pd.DataFrame:
    n = len(decisions)
    out = np.full((n, 2), np.nan)
    spread = np.full((n, 2), np.nan)
    filtered = np.full((n, len(columns)), np.nan)
    for i, d in enumerate(decisions):
        if d.output is not None:
            out[i], spread[i] = d.output, d.spread
        if d.filtered is not None:
            filtered[i] = d.filtered
    table = pd.DataFrame(
        {
            "frame": np.arange(n, dtype=np.int64),
            "t_s": np.arange(n) / rate_hz,
            "status": [d.status for d in decisions],
            "sent": [d.sent for d in decisions],
            "el_x": out[:, 0],
            "el_y": out[:, 1],
            "sd_el_x": spread[:, 0],
            "sd_el_y": spread[:, 1],
            "clamped": [d.clamped for d in decisions],
        }
    )
    for k, c in enumerate(columns):
        table[f"live_{c}"] = filtered[:, k]
    return table


def stream_recording(
    module,
    meta: Mapping,
    frames: FloatArray,
    /,
    *,
    cfg: LiveRules,
    rate_hz: float = 120.0,
    needed: NDArray[np.bool_] | None = None,
) -> pd.DataFrame:
    """Every frame of ``frames`` (frames x the model's ``columns``, deg) through the live
    path; one row per frame: ``status`` and ``sent`` as the service logs them, the answer
    (``el_x``, ``el_y``, NaN where none is sent), the spread, and ``live_<column>``: the
    filtered input that entered the window (NaN where the frame did not).

    ``module`` None runs the frame rules and the filter only (answers are zeros).
    ``needed`` (bool per frame): run the network only for the answers at these frames (the
    others are NaN); the frame rules still see every frame."""
    columns = list(meta["columns"])
    window, members = int(meta["window"]), int(meta.get("members", 1))
    outputs = tuple(meta.get("outputs", ELBOW))
    packets = datagrams(frames, rate_hz=rate_hz)
    goal = goal_indices(columns)
    recorder = _Recorder(len(columns), window, goal)
    first = _decide_all(FrameHandler(recorder, cfg, outputs=outputs), packets, len(columns))
    if module is None:
        return _table(first, columns, rate_hz)
    keep = _needed_windows(recorder, first, needed)
    predicted = _batched(module, recorder.windows, members, keep)
    replayer = _Replayer(
        module,
        n_inputs=len(columns),
        window=window,
        members=members,
        windows=recorder.windows,
        outputs=predicted,
        goal=goal,
    )
    decisions = _decide_all(FrameHandler(replayer, cfg, outputs=outputs), packets, len(columns))
    table = _table(decisions, columns, rate_hz)
    if needed is not None:
        answers = ["el_x", "el_y", "sd_el_x", "sd_el_y"]
        table.loc[~np.asarray(needed, dtype=bool), answers] = np.nan
    return table
