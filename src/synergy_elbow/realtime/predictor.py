"""The per-frame logic of the service, free of sockets: filter, window and the bad-frame rules.

``Predictor`` keeps the last ``window`` input frames exactly as ``train.make_windows`` builds
them (before ``window`` frames have arrived, the first frame fills the earlier slots) and
runs the exported model (or every member of an exported ensemble) on them. ``FrameHandler``
decides, for each datagram, whether it is predicted, answered with the last valid output, or
only logged (docs/realtime.md, "Bad frames", is the full table):

* a parsed frame with a new ``seq`` within ``max_jump`` of the last one is low-passed
  causally (``live.CausalLowpass``) and predicted (``ok``); when ``seq`` skipped numbers
  (``gap``) the missing frames are first filled by linear interpolation between the last
  valid frame and this one and filtered, so the filter and the window keep their 1/120 s
  spacing (more than ``max_jump`` missing: the filter and window restart at this frame);
* ``seq == 0`` after higher numbers starts a new stream (window and filter reset);
* a ``seq`` more than ``max_jump`` away is a stray (``seq_jump`` ahead, ``out_of_order``
  behind) and ignored, unless ``resync_frames`` consecutive frames continue that numbering:
  then the sender restarted, and the stream follows it (``resync``);
* a repeated ``seq`` (``duplicate``) or an older one (``out_of_order``) is dropped;
* a frame with a readable ``seq`` but bad values (``field_count``, ``not_finite``,
  ``out_of_range`` beyond the physiological bound) is answered with the last valid
  prediction (sent as ``held``) and counts as missing; so is a non-finite network output
  (``bad_output``);
* a datagram without a readable ``seq`` or ``t`` (``malformed``) is only logged.

Every answer is clamped to the configured range of motion and finite; nothing is sent before
the first valid prediction.
"""

import math
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from synergy_elbow.angles import ELBOW
from synergy_elbow.realtime.live import CausalLowpass, LiveConfig
from synergy_elbow.realtime.protocol import Frame, FrameError

FloatArray = NDArray[np.float64]


def ensemble_stats(members: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mean and SD (ddof 1; 0 for one member) over axis -2 of (..., members, outputs)."""
    mean = members.mean(axis=-2)
    if members.shape[-2] < 2:
        return mean, np.zeros_like(mean)
    return mean, members.std(axis=-2, ddof=1)


def run_module(module, windows: torch.Tensor, *, members: int) -> NDArray[np.float64]:
    """(batch, members, outputs) degrees of an exported model or ensemble on ``windows``."""
    with torch.inference_mode():
        if members > 1:
            return module.members(windows).numpy()
        return module(windows).numpy()[:, None, :]


class Predictor:
    """Sliding window of input angles (deg) -> elbow angles (deg) through the exported model.

    ``module`` None predicts zeros (a stream of the frame rules and the filter only)."""

    def __init__(
        self, module: torch.nn.Module | None, *, n_inputs: int, window: int, members: int = 1
    ) -> None:
        self.module = module
        self.window = window
        self.n_inputs = n_inputs
        self.members = members
        self._win = np.zeros((window, n_inputs), dtype=np.float64)
        self._tensor = torch.from_numpy(self._win).unsqueeze(0)
        self.count = 0

    def reset(self) -> None:
        """Forget the frames seen: the next frame pads the window again."""
        self.count = 0

    def push(self, values: NDArray[np.float64]) -> None:
        """Append one frame (n_inputs,) without predicting."""
        if self.count == 0:
            self._win[:] = values
        else:
            self._win[:-1] = self._win[1:]
            self._win[-1] = values
        self.count += 1

    def predict(self) -> tuple[FloatArray, FloatArray]:
        """Elbow angles (deg) of the current window and their ensemble SD (deg)."""
        if self.module is None:
            return np.zeros(2), np.zeros(2)
        out = run_module(self.module, self._tensor, members=self.members)[0]
        return ensemble_stats(out)

    def window_values(self) -> NDArray[np.float64]:
        """A copy of the current window (window, n_inputs), oldest first."""
        return self._win.copy()


@dataclass
class Decision:
    """What to do with one datagram: log ``status``; send ``output`` (or nothing) as
    ``sent`` (``ok``, ``unsure`` or ``held``) with ``spread``; ``note`` for the log;
    ``filtered``: the newest filtered input frame when this frame entered the window."""

    status: str
    seq: int | None
    output: NDArray[np.float64] | None = None
    sent: str = ""
    note: str = ""
    spread: NDArray[np.float64] | None = None
    filtered: NDArray[np.float64] | None = None
    clamped: bool = False


class FrameHandler:
    """Sequence bookkeeping, the causal filter and the bad-frame rules around a
    :class:`Predictor` (module docstring)."""

    def __init__(
        self,
        predictor: Predictor,
        cfg: LiveConfig | None = None,
        *,
        outputs: tuple[str, ...] = ELBOW,
    ) -> None:
        self.predictor = predictor
        self.cfg = cfg or LiveConfig()
        self.rom_lo, self.rom_hi = self.cfg.rom(list(outputs))
        self.lowpass = (
            CausalLowpass(
                cutoff_hz=self.cfg.cutoff_hz,
                order=self.cfg.order,
                fs_hz=self.cfg.fs_hz,
                n_channels=predictor.n_inputs,
            )
            if self.cfg.filter
            else None
        )
        self.reset()

    def reset(self) -> None:
        """A new stream: no window, no filter state, no held output."""
        self.predictor.reset()
        if self.lowpass is not None:
            self.lowpass.reset()
        self.last_seq: int | None = None
        self.last_valid_seq: int | None = None
        self.last_values: FloatArray | None = None
        self.last_output: FloatArray | None = None
        self.last_spread: FloatArray | None = None
        self._run_last: int | None = None
        self._run_len = 0

    # --- sequence numbers -------------------------------------------------------------------

    def _accept(self, seq: int, *, follow: bool) -> str | None:
        """None when ``seq`` is taken (possibly restarting the stream), else the status of a
        frame that is dropped. ``follow``: a far-away ``seq`` counts towards a resync."""
        last = self.last_seq
        if last is None:
            return None
        if seq == 0 and last > 0:
            self.reset()
            return None
        if seq == last:
            return "duplicate"
        ahead = seq - last
        if abs(ahead) <= self.cfg.max_jump:
            self._run_len = 0
            return None if ahead > 0 else "out_of_order"
        if follow:
            continues = self._run_len > 0 and seq == (self._run_last or 0) + 1
            self._run_len = self._run_len + 1 if continues else 1
            self._run_last = seq
            if self._run_len >= self.cfg.resync_frames:
                self.reset()
                return None
        return "seq_jump" if ahead > 0 else "out_of_order"

    # --- frames -----------------------------------------------------------------------------

    def _push(self, values: FloatArray) -> FloatArray:
        filtered = values if self.lowpass is None else self.lowpass.step(values)
        self.predictor.push(filtered)
        return filtered

    def _fill_gap(self, seq: int, values: FloatArray) -> tuple[int, str]:
        if self.last_valid_seq is None or self.last_values is None:
            return 0, ""
        missing = seq - self.last_valid_seq - 1
        if missing > self.cfg.max_jump:
            self.predictor.reset()
            if self.lowpass is not None:
                self.lowpass.reset()
            return missing, "; window and filter restarted"
        for k in range(1, missing + 1):
            w = k / (missing + 1)
            self._push((1.0 - w) * self.last_values + w * values)
        return missing, ""

    def _bad(self, status: str, seq: int, note: str) -> Decision:
        self.last_seq = seq
        if self.last_output is None:
            return Decision(status, seq, note=f"{note}; nothing to hold")
        return Decision(status, seq, self.last_output, "held", note, self.last_spread)

    def frame(self, frame: Frame) -> Decision:
        """Decide on a parsed frame."""
        restarted = self.last_seq is not None and frame.seq != 0
        stale = self._accept(frame.seq, follow=True)
        if stale is not None:
            return Decision(stale, frame.seq, note=f"last seq {self.last_seq}")
        resync = restarted and self.last_seq is None
        if len(frame.values) != self.predictor.n_inputs:
            return self._bad("field_count", frame.seq, "wrong number of values")
        if max(map(abs, frame.values)) > self.cfg.input_bound_deg:
            bound = self.cfg.input_bound_deg
            return self._bad("out_of_range", frame.seq, f"an input beyond ±{bound:g} deg")
        values = np.array(frame.values, dtype=np.float64)
        missing, restart_note = self._fill_gap(frame.seq, values)
        filtered = self._push(values)
        mean, spread = self.predictor.predict()
        if not all(map(math.isfinite, (*mean, *spread))):
            return self._bad("bad_output", frame.seq, "the model gave a non-finite output")
        output = np.minimum(np.maximum(mean, self.rom_lo), self.rom_hi)
        clamped = bool((output != mean).any())
        self.last_seq = self.last_valid_seq = frame.seq
        self.last_values, self.last_output, self.last_spread = values, output, spread
        sent = "unsure" if max(spread) > self.cfg.unsure_sd_deg else "ok"
        status, note = "ok", "clamped to the range of motion" if clamped else ""
        if missing > 0:
            status, note = "gap", f"{missing} missing{restart_note}" + (f"; {note}" if note else "")
        elif resync:
            status, note = "resync", f"stream restarted at seq {frame.seq}"
        return Decision(status, frame.seq, output, sent, note, spread, filtered, clamped)

    def error(self, err: FrameError) -> Decision:
        """Decide on a datagram that did not parse."""
        seq = err.seq
        if seq is None or err.reason == "malformed":
            return Decision(err.reason, seq, note=str(err))
        stale = self._accept(seq, follow=False)
        if stale is not None:
            return Decision(err.reason, seq, note=f"{err}; {stale}")
        return self._bad(err.reason, seq, str(err))
