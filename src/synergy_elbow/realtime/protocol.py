"""The wire formats of the real-time predictor (docs/realtime.md), UTF-8 text datagrams.

Input frame, one per datagram: ``seq t v1 ... vn`` separated by single spaces (any
whitespace is accepted), optionally ending in a newline. ``seq`` is a non-negative integer
that increases by one per frame, ``t`` the sender's time stamp in seconds, ``v1 .. vn`` the
model's input angles in degrees in the order of the model's ``columns``
(e.g. ``sh_x sh_y sh_z`` or ``sh_x sh_y sh_z hd_x hd_y hd_z``).

Output datagram, one per answered frame: ``seq t el_x el_y status sd_el_x sd_el_y`` with
``seq`` and ``t`` echoed from the input frame, the elbow angles in degrees (6 decimals, within
the range of motion), ``status`` ``ok`` (a fresh prediction), ``unsure`` (a fresh prediction
whose ensemble spread is above the threshold) or ``held`` (the frame was bad: the last valid
prediction repeated), then the ensemble spread (SD across members, degrees; 0 for a single
model). Input is ASCII only, with bounded lengths (``MAX_FRAME_BYTES``, ``MAX_FIELD_CHARS``).
"""

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

MAX_DATAGRAM = 65507
"""Largest UDP payload on IPv4."""


class FrameError(ValueError):
    """A datagram that is not a usable frame; ``reason`` is the status word for the log,
    ``seq`` and ``t`` the sequence number and time stamp when they could be read."""

    def __init__(
        self, reason: str, message: str, seq: int | None = None, t: float | None = None
    ) -> None:
        super().__init__(message)
        self.reason = reason
        self.seq = seq
        self.t = t


@dataclass(frozen=True, slots=True)
class Frame:
    """One input frame: sequence number, sender time (s) and the input angles (deg)."""

    seq: int
    t: float
    values: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class Output:
    """One output datagram: the echoed frame keys, elbow angles (deg) and the status."""

    seq: int
    t: float
    values: tuple[float, ...]
    status: str
    spread: tuple[float, ...] = ()
    """Ensemble SD per output, degrees (empty when the sender sent none)."""


MAX_FRAME_BYTES = 512
"""Longest input datagram accepted (a 6-value frame in ``repr`` precision is under 200);
longer ones are ``malformed``. The service reads one byte more to see them."""
MAX_FIELD_CHARS = 32
"""Longest field accepted (``repr`` of a float is at most 24 characters)."""
MAX_SEQ_DIGITS = 18
"""``seq`` fits a signed 64-bit integer (at 120 Hz that is 2.4 billion years of frames)."""
_SEQ = re.compile(rf"[0-9]{{1,{MAX_SEQ_DIGITS}}}")
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)


def _seq_of(word: str) -> int:
    if not _SEQ.fullmatch(word):
        raise ValueError("not a whole number >= 0")
    return int(word)


def _number(word: str) -> float:
    """An ASCII decimal number (Python's ``float`` also takes ``1_0`` and Unicode digits);
    ``nan``/``inf`` give a non-finite float, anything else raises ValueError."""
    if _NUMBER.fullmatch(word) or _NON_FINITE.fullmatch(word):
        return float(word)
    raise ValueError(f"{word[:20]!r} is not a number")


def _time_of(words: list[str]) -> float | None:
    try:
        t = _number(words[1])
    except (IndexError, ValueError):
        return None
    return t if math.isfinite(t) else None


def _words(data: bytes | str) -> list[str]:
    raw = data.encode("utf-8", "replace") if isinstance(data, str) else data
    if len(raw) > MAX_FRAME_BYTES:
        raise FrameError("malformed", f"datagram of {len(raw)}+ bytes, at most {MAX_FRAME_BYTES}")
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        raise FrameError("malformed", "not ASCII text") from None
    words = text.split()
    if not words:
        raise FrameError("malformed", "empty datagram")
    long = [w for w in words if len(w) > MAX_FIELD_CHARS]
    if long:
        limit = MAX_FIELD_CHARS
        raise FrameError("malformed", f"a field of {len(long[0])} characters (max {limit})")
    return words


def parse_frame(data: bytes | str, n_values: int) -> Frame:
    """Parse an input datagram; raises :class:`FrameError` with reason ``malformed``
    (too long, not ASCII, a field too long, no whole-number ``seq`` of at most 18 digits,
    a ``t`` that is not a finite number), ``field_count`` (not ``n_values`` values) or
    ``not_finite`` (a value that is NaN, inf or not a number)."""
    words = _words(data)
    try:
        seq = _seq_of(words[0])
    except ValueError:
        raise FrameError("malformed", f"seq {words[0][:20]!r} is not a whole number >= 0") from None
    t = _time_of(words)
    if t is None:
        raise FrameError("malformed", "t is missing or not a finite number", seq)
    if len(words) != n_values + 2:
        raise FrameError(
            "field_count", f"{len(words)} fields, expected {n_values + 2} (seq, t, values)", seq, t
        )
    try:
        values = tuple(_number(w) for w in words[2:])
    except ValueError:
        raise FrameError("not_finite", "a field is not a number", seq, t) from None
    if not all(math.isfinite(v) for v in values):
        raise FrameError("not_finite", "a value is NaN or infinite", seq, t)
    return Frame(seq, t, values)


def format_frame(seq: int, t: float, values: Sequence[float] | np.ndarray) -> bytes:
    """An input datagram (``repr`` precision for the values, so parsing is exact)."""
    body = " ".join(repr(float(v)) for v in values)
    return f"{int(seq)} {float(t)!r} {body}\n".encode()


def format_output(
    seq: int,
    t: float,
    values: Sequence[float] | np.ndarray,
    status: str,
    spread: Sequence[float] | np.ndarray | None = None,
) -> bytes:
    """An output datagram: ``seq t el_x el_y status`` then, when given, the ensemble spread
    per output (``sd_el_x sd_el_y``, degrees); numbers with 6 decimals."""
    body = " ".join(f"{float(v):.6f}" for v in values)
    tail = "" if spread is None else " " + " ".join(f"{float(v):.6f}" for v in spread)
    return f"{int(seq)} {float(t)!r} {body} {status}{tail}\n".encode()


def parse_output(data: bytes | str, n_values: int = 2) -> Output:
    """Inverse of :func:`format_output` (for receivers and tests): the first five fields,
    and the spread fields after them when present; raises ``FrameError``."""
    text = data.decode("utf-8") if isinstance(data, bytes) else data
    words = text.split()
    if len(words) not in (n_values + 3, 2 * n_values + 3):
        raise FrameError("field_count", f"{len(words)} fields, expected {n_values + 3} or more")
    try:
        seq, t = _seq_of(words[0]), float(words[1])
        values = tuple(float(w) for w in words[2 : 2 + n_values])
        spread = tuple(float(w) for w in words[3 + n_values :])
    except ValueError:
        raise FrameError("malformed", "a field is not a number") from None
    return Output(seq, t, values, words[2 + n_values], spread)
