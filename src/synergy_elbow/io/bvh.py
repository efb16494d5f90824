"""A BVH reader and writer (numpy/scipy only) for Axis Neuron exports and other skeletons.

What real exports contain and this reader accepts: CRLF or LF line endings (and a UTF-8 BOM),
tabs or spaces, blank lines anywhere (also between ``MOTION`` and ``Frames:``), 6 channels on
every joint ("with displacement") or 3 rotation channels on non-root joints, any Euler
channel order per joint (Axis Neuron writes ``Yrotation Xrotation Zrotation``), any frame
time. Every problem raises :class:`RecordingError` naming the file and the line.

Conventions (the BVH standard): a joint's local rotation is the product of its rotation
channels in the order listed (intrinsic; ``Y X Z`` is ``Ry @ Rx @ Rz``), acting on column
vectors; its local translation is the ``OFFSET``, each component replaced by a position
channel where the joint has one. Global rotation ``G = G_parent @ R_local``; position
``p = p_parent + G_parent @ t_local``; an end site sits at ``p + G @ offset``.
"""

import io
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from synergy_elbow.io.plain import MAX_ROTATION_DEG, RecordingError, check_bound, check_rate, fail

FloatArray = NDArray[np.float64]
ROTATION_CHANNELS = {"xrotation": "X", "yrotation": "Y", "zrotation": "Z"}
POSITION_CHANNELS = {"xposition": 0, "yposition": 1, "zposition": 2}


@dataclass(frozen=True)
class Joint:
    """One joint of the hierarchy: its channels start at column ``first`` of the motion."""

    name: str
    parent: str | None
    offset: tuple[float, float, float]
    channels: tuple[str, ...]
    first: int
    line: int
    end_site: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class BvhMotion:
    """A parsed BVH file: hierarchy, frame time and the (frames x channels) motion values."""

    path: str
    joints: dict[str, Joint]
    frame_time_s: float
    values: FloatArray
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_frames(self) -> int:
        return int(self.values.shape[0])

    def parent_of(self, name: str) -> str | None:
        """Parent joint name (``None`` for the root)."""
        return self.joints[name].parent

    def has_joint(self, name: str) -> bool:
        return name in self.joints

    def local_rotation(self, name: str) -> Rotation:
        """Per-frame local rotation of one joint (identity where it has no rotation channel)."""
        joint = self.joints[name]
        axes = [
            (ROTATION_CHANNELS[c.lower()], i)
            for i, c in enumerate(joint.channels)
            if c.lower() in ROTATION_CHANNELS
        ]
        if not axes:
            return Rotation.identity(self.n_frames)
        seq = "".join(a for a, _ in axes)
        cols = [joint.first + i for _, i in axes]
        return Rotation.from_euler(seq, self.values[:, cols], degrees=True)

    def local_translation(self, name: str) -> FloatArray:
        """Per-frame local translation (frames, 3) in file units."""
        joint = self.joints[name]
        out = np.tile(np.asarray(joint.offset, dtype=float), (self.n_frames, 1))
        for i, c in enumerate(joint.channels):
            if c.lower() in POSITION_CHANNELS:
                out[:, POSITION_CHANNELS[c.lower()]] = self.values[:, joint.first + i]
        return out

    def global_rotation(self, name: str) -> Rotation:
        """Per-frame rotation of a joint's frame in the BVH world frame."""
        key = ("R", name)
        if key not in self._cache:
            local = self.local_rotation(name)
            parent = self.parent_of(name)
            self._cache[key] = local if parent is None else self.global_rotation(parent) * local
        return self._cache[key]

    def position(self, name: str) -> FloatArray:
        """Per-frame position (frames, 3) of a joint in the BVH world frame, file units."""
        key = ("p", name)
        if key not in self._cache:
            t = self.local_translation(name)
            parent = self.parent_of(name)
            if parent is None:
                self._cache[key] = t
            else:
                self._cache[key] = self.position(parent) + self.global_rotation(parent).apply(t)
        return self._cache[key]

    def end_position(self, name: str) -> FloatArray:
        """Position of a joint's end site (its own position when it has none)."""
        end = self.joints[name].end_site
        if end is None:
            return self.position(name)
        return self.position(name) + self.global_rotation(name).apply(np.asarray(end))

    def forward_kinematics(self, names: Sequence[str] | None = None) -> dict[str, FloatArray]:
        """Positions (frames, 3) of the given joints (default: all), file units."""
        return {n: self.position(n) for n in (names or list(self.joints))}


# --- tokenising --------------------------------------------------------------------------------


def _lines(path: Path) -> list[str]:
    raw = path.read_bytes()
    if not raw.strip():
        raise fail(path, "empty file: expected a BVH file starting with HIERARCHY")
    text = raw.decode("utf-8-sig", errors="replace")
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


class _Tokens:
    """Whitespace tokens with their 1-based line numbers, up to the MOTION keyword."""

    def __init__(self, path: Path, lines: list[str]) -> None:
        self.path = path
        self.items: list[tuple[str, int]] = []
        self.motion_line: int | None = None
        for number, line in enumerate(lines, start=1):
            words = line.split()
            if words and words[0].upper() == "MOTION":
                self.motion_line = number
                break
            self.items += [(w, number) for w in words]
        self.pos = 0

    def next(self, expected: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            last = self.items[-1][1] if self.items else 1
            raise fail(self.path, f"unexpected end of the hierarchy: expected {expected}", last)
        self.pos += 1
        return self.items[self.pos - 1]

    def number(self, what: str) -> float:
        word, line = self.next(what)
        try:
            return float(word)
        except ValueError:
            raise fail(self.path, f"{what}: {word!r} is not a number", line) from None

    def keyword(self, word: str) -> int:
        got, line = self.next(word)
        if got.upper() != word.upper():
            raise fail(self.path, f"expected {word!r}, found {got!r}", line)
        return line


# --- hierarchy ---------------------------------------------------------------------------------


def _offset(tok: _Tokens) -> tuple[float, float, float]:
    tok.keyword("OFFSET")
    x, y, z = (tok.number("OFFSET value") for _ in range(3))
    return (x, y, z)


def _channels(tok: _Tokens, name: str) -> tuple[str, ...]:
    word, line = tok.next("CHANNELS or a child")
    if word.upper() != "CHANNELS":
        tok.pos -= 1
        return ()
    count = tok.number("CHANNELS count")
    if count != int(count) or not 0 <= count <= 6:
        raise fail(tok.path, f"joint {name!r}: CHANNELS count {count:g} not in 0..6", line)
    names = tuple(tok.next("a channel name")[0] for _ in range(int(count)))
    known = ROTATION_CHANNELS.keys() | POSITION_CHANNELS.keys()
    unknown = [c for c in names if c.lower() not in known]
    if unknown:
        raise fail(
            tok.path,
            f"joint {name!r}: unknown channel {unknown[0]!r} (expected "
            "Xposition..Zposition, Xrotation..Zrotation)",
            line,
        )
    if len({c.lower() for c in names}) != len(names):
        raise fail(tok.path, f"joint {name!r}: a channel is listed twice", line)
    return names


@dataclass
class _Hierarchy:
    joints: dict[str, Joint] = field(default_factory=dict)
    n_channels: int = 0


def _joint(tok: _Tokens, h: _Hierarchy, parent: str | None, kind: str) -> None:
    name, line = tok.next(f"the {kind} name")
    if name in h.joints:
        raise fail(
            tok.path, f"duplicated joint name {name!r} (first on line {h.joints[name].line})", line
        )
    tok.keyword("{")
    offset = _offset(tok)
    channels = _channels(tok, name)
    first = h.n_channels
    h.n_channels += len(channels)
    h.joints[name] = Joint(name, parent, offset, channels, first, line)
    while True:
        word, wline = tok.next("JOINT, End Site or }")
        upper = word.upper()
        if upper == "}":
            return
        if upper == "JOINT":
            _joint(tok, h, name, "JOINT")
        elif upper == "END":
            tok.keyword("Site")
            tok.keyword("{")
            end = _offset(tok)
            tok.keyword("}")
            j = h.joints[name]
            h.joints[name] = Joint(j.name, j.parent, j.offset, j.channels, j.first, j.line, end)
        else:
            raise fail(
                tok.path, f"expected JOINT, End Site or }} in {name!r}, found {word!r}", wline
            )


def _hierarchy(path: Path, lines: list[str]) -> tuple[_Hierarchy, int]:
    tok = _Tokens(path, lines)
    first = tok.items[0] if tok.items else ("", 1)
    if first[0].upper() != "HIERARCHY":
        raise fail(path, f"not a BVH file: expected HIERARCHY, found {first[0]!r}", first[1])
    tok.pos = 1
    h = _Hierarchy()
    tok.keyword("ROOT")
    _joint(tok, h, None, "ROOT")
    if tok.pos < len(tok.items):
        word, line = tok.items[tok.pos]
        raise fail(path, f"expected MOTION after the hierarchy, found {word!r}", line)
    if tok.motion_line is None:
        raise fail(path, "truncated file: no MOTION block after the hierarchy", len(lines))
    return h, tok.motion_line


# --- motion ------------------------------------------------------------------------------------


def _header_value(path: Path, numbered: Iterator[tuple[int, str]], label: str) -> tuple[str, int]:
    for number, line in numbered:
        if not line.strip():
            continue
        head, sep, value = line.partition(":")
        if not sep or head.strip().lower() != label.lower():
            raise fail(
                path, f"truncated MOTION block: expected '{label}:', found {line.strip()!r}", number
            )
        return value.strip(), number
    raise fail(path, f"truncated MOTION block: no '{label}:' line")


def _frame_header(path: Path, lines: list[str], motion_line: int) -> tuple[int, float, int]:
    numbered = iter((i + 1, lines[i]) for i in range(motion_line, len(lines)))
    text, line = _header_value(path, numbered, "Frames")
    try:
        n = int(text)
    except ValueError:
        raise fail(path, f"Frames: {text!r} is not a whole number", line) from None
    if n <= 0:
        raise fail(path, f"Frames: {n}, expected at least one frame", line)
    text, tline = _header_value(path, numbered, "Frame Time")
    try:
        dt = float(text)
    except ValueError:
        raise fail(path, f"Frame Time: {text!r} is not a number", tline) from None
    if not np.isfinite(dt) or dt <= 0:
        raise fail(path, f"Frame Time: {text}, expected a positive time in seconds", tline)
    check_rate(path, 1.0 / dt, f"Frame Time: {text} s", tline)
    return n, dt, tline


def _bad_frame(path: Path, lines: list[tuple[int, str]], channels: list[str]) -> RecordingError:
    """Slow scan that names the first bad frame line (only run when the fast parse failed)."""
    for number, line in lines:
        words = line.split()
        if len(words) != len(channels):
            return fail(
                path,
                f"{len(words)} values on the frame, expected {len(channels)} (one per channel)",
                number,
            )
        for word, channel in zip(words, channels, strict=True):
            try:
                value = float(word)
            except ValueError:
                return fail(path, f"{channel}: {word!r} is not a number", number)
            if not np.isfinite(value):
                return fail(path, f"{channel}: {word!r} is not a finite number", number)
    return fail(path, "unreadable MOTION block")


def _frames(
    path: Path, lines: list[str], start: int, n: int, channels: list[str], frames_line: int
) -> FloatArray:
    body = [(i + 1, lines[i]) for i in range(start, len(lines)) if lines[i].strip()]
    if len(body) < n:
        last = body[-1][0] if body else start
        raise fail(
            path,
            f"truncated MOTION block: 'Frames: {n}' (line {frames_line}) but "
            f"only {len(body)} frame lines",
            last,
        )
    if len(body) > n:
        raise fail(
            path,
            f"{len(body)} frame lines, more than 'Frames: {n}' (line {frames_line})",
            body[n][0],
        )
    if not channels:
        return np.zeros((n, 0))
    try:
        values = np.loadtxt(io.StringIO("\n".join(t for _, t in body)), ndmin=2, comments=None)
    except ValueError:
        raise _bad_frame(path, body, channels) from None
    if values.shape[1] != len(channels) or not np.all(np.isfinite(values)):
        raise _bad_frame(path, body, channels)
    rotation = [
        i for i, c in enumerate(channels) if c.rsplit(".", 1)[-1].lower() in ROTATION_CHANNELS
    ]
    check_bound(
        path,
        values[:, rotation],
        [channels[i] for i in rotation],
        [number for number, _ in body],
        limit_deg=MAX_ROTATION_DEG,
        why="not a rotation in degrees",
    )
    return values


def read_bvh(path: str | os.PathLike) -> BvhMotion:
    """Parse a BVH file, checking every line; raises :class:`RecordingError` on any problem."""
    path = Path(path)
    if not path.exists():
        raise fail(path, "file not found")
    lines = _lines(path)
    h, motion_line = _hierarchy(path, lines)
    n, dt, time_line = _frame_header(path, lines, motion_line)
    frames_line = next(i + 1 for i in range(motion_line, len(lines)) if lines[i].strip())
    channels = [f"{j.name}.{c}" for j in h.joints.values() for c in j.channels]
    values = _frames(path, lines, time_line, n, channels, frames_line)
    return BvhMotion(str(path), h.joints, dt, values)


def rest_position(joints: Mapping[str, Joint], name: str) -> FloatArray:
    """A joint's position in the rest pose (every rotation zero, the BVH T-pose): the sum of
    the OFFSETs from the root down to it, file units, BVH world frame."""
    total = np.zeros(3)
    current: str | None = name
    while current is not None:
        total += np.asarray(joints[current].offset, dtype=float)
        current = joints[current].parent
    return total


def read_hierarchy(path: str | os.PathLike) -> dict[str, Joint]:
    """Only the joints of a BVH file (cheap: stops at MOTION)."""
    path = Path(path)
    if not path.exists():
        raise fail(path, "file not found")
    return _hierarchy(path, _lines(path))[0].joints
