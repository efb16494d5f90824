"""Raw recordings on disk: the plain CSV, Axis Neuron BVH and CSV exports, their sidecars.

:func:`load_recording` reads any of them, recognised by content (not only the extension),
into the canonical recording: ``time_s`` at the pipeline rate and the SPEC §2 angle columns
(degrees) the file can provide. ``docs/importing.md`` documents the formats, the frame
mapping and the resampling. Every bad file raises :class:`RecordingError` (a ``ValueError``)
naming the file and, where there is one, the line. :func:`read_vicon_markers` reads a Vicon
Nexus trajectory export (marker positions in metres, not a joint-angle recording).
"""

import os
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from synergy_elbow.angles import ANGLE_COLUMNS, ELBOW, HEAD, SHOULDER
from synergy_elbow.io.angles import (
    BVH_TO_THORAX,
    chain,
    decompose,
    segment_rotations,
)
from synergy_elbow.io.axis_csv import (
    AxisCsv,
    frame_rate_hz,
    header_columns,
    looks_like_axis_csv,
    read_axis_csv,
)
from synergy_elbow.io.bvh import BvhMotion, Joint, read_bvh, read_hierarchy, rest_position
from synergy_elbow.io.mapped import mapped_columns, read_mapped_csv
from synergy_elbow.io.plain import (
    EVENT_COLUMNS,
    RecordingError,
    check_plain_rate,
    fail,
    read_events,
    read_plain_csv,
    sidecar_paths,
    write_recording,
)
from synergy_elbow.io.resample import METHODS, output_times, resample_angles, resample_rotations
from synergy_elbow.io.sidecar import read_meta
from synergy_elbow.io.skeleton import JointNames
from synergy_elbow.io.vicon import read_vicon_markers

__all__ = [
    "EVENT_COLUMNS",
    "RecordingError",
    "available_columns",
    "load_recording",
    "read_events",
    "read_meta",
    "read_plain_csv",
    "read_vicon_markers",
    "recording_format",
    "sidecar_paths",
    "write_recording",
]

_JOINT_OPTIONS = {f"{f.name}_joint": f.name for f in fields(JointNames)}
_OPTIONS = {
    "fs_hz",
    "resample",
    "length_unit_m",
    "columns",
    "parents",
    "check_arm_side",
    "column_map",
    "angle_unit",
    "source_fs_hz",
    "time_column",
    *_JOINT_OPTIONS,
}


def recording_format(path: str | os.PathLike, *, column_map: Any = None) -> str:
    """``"mapped"`` when a ``column_map`` is given (declared, never guessed); else
    ``"bvh"``, ``"axis_csv"`` or ``"plain"``, from the content (the suffix breaks a tie:
    an empty or unreadable file is judged by its extension)."""
    if column_map is not None:
        return "mapped"
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096).decode("utf-8-sig", errors="replace").lstrip()
    except OSError:
        head = ""
    if head.upper().startswith("HIERARCHY"):
        return "bvh"
    if not head:
        return "bvh" if path.suffix.lower() == ".bvh" else "plain"
    if path.suffix.lower() == ".bvh" and "," not in head.split("\n", 1)[0]:
        return "bvh"
    header = head.split("\n", 1)[0]
    columns = [c.strip() for c in header.replace("\t", ",").split(",")]
    if looks_like_axis_csv([c for c in columns if c not in ANGLE_COLUMNS]):
        return "axis_csv"
    return "plain"


def _joint_names(options: dict[str, Any]) -> JointNames:
    given = {_JOINT_OPTIONS[k]: v for k, v in options.items() if k in _JOINT_OPTIONS}
    return JointNames(**given)


def _check_options(options: dict[str, Any]) -> None:
    unknown = sorted(set(options) - _OPTIONS)
    if unknown:
        raise TypeError(f"load_recording: unknown options {unknown}; allowed {sorted(_OPTIONS)}")
    method = options.get("resample", "poly")
    if method not in METHODS:
        raise ValueError(f"load_recording: resample must be one of {METHODS}, got {method!r}")


def _check_joints(path: Path, source: BvhMotion | AxisCsv, names: JointNames) -> JointNames:
    """Required joints and the chains between them must exist; a missing head is dropped."""
    for field_name in ("trunk", "upper_arm", "forearm"):
        joint = getattr(names, field_name)
        if not source.has_joint(joint):
            raise fail(
                path,
                f"missing joint {joint!r} (config data.importer.{field_name}_joint"
                f"); the file has {_some(source)}",
            )
    if names.head is not None and not source.has_joint(names.head):
        names = JointNames(**{**names.__dict__, "head": None})
    pairs = [(names.trunk, names.upper_arm), (names.upper_arm, names.forearm)]
    pairs += [(names.trunk, names.head)] if names.head else []
    for ref, joint in pairs:
        absent = [j for j in chain(source, ref, joint) if not source.has_joint(j)]
        if absent:
            raise fail(path, f"missing joint {absent[0]!r} on the chain from {ref!r} to {joint!r}")
    return names


def check_arm_side(path: Path, joints: dict[str, Joint], names: JointNames) -> None:
    """The configured (right) upper arm must sit on the body's right in the rest pose: its
    OFFSET chain from the trunk joint points along the BVH frame's lateral axis to the right
    (Perception Neuron: -X; thorax Z = right, ``BVH_TO_THORAX``). On the left, the file's
    Left/Right labels look swapped and the importer would read the other arm."""
    offset = rest_position(joints, names.upper_arm) - rest_position(joints, names.trunk)
    right = float((BVH_TO_THORAX @ offset)[2])
    if right > 0:
        return
    raise fail(
        path,
        f"joint {names.upper_arm!r} (data.importer.upper_arm_joint) sits on the body's "
        f"{'left' if right < 0 else 'midline'} in the rest pose: the OFFSETs from "
        f"{names.trunk!r} to it sum to X = {offset[0]:+g}, and the right is -X (Perception "
        "Neuron). The Left/Right arm labels look swapped; for a skeleton mirrored on purpose "
        "set data.importer.check_arm_side: false",
        joints[names.upper_arm].line,
    )


def _some(source: BvhMotion | AxisCsv) -> str:
    names = list(source.joints if isinstance(source, BvhMotion) else source.euler)
    return ", ".join(names[:8]) + (" ..." if len(names) > 8 else "")


def _angles(
    source: BvhMotion | AxisCsv,
    names: JointNames,
    *,
    fs_in_hz: float,
    fs_hz: float,
    method: str,
) -> pd.DataFrame:
    n = source.n_frames
    rotations = segment_rotations(source, names, n)
    if method == "slerp" and n >= 2:
        rotations = resample_rotations(rotations, fs_in_hz=fs_in_hz, fs_out_hz=fs_hz)
        angles = decompose(rotations)
        angles.insert(0, "time_s", output_times(n, fs_in_hz, fs_hz))
        return angles
    angles = decompose(rotations)
    if isinstance(source, AxisCsv):  # a missing value stays missing (check_recording fills)
        used = {
            j
            for ref, jt in ((names.trunk, names.forearm), (names.trunk, names.head))
            if jt
            for j in chain(source, ref, jt)
        }
        angles.loc[source.missing_rows(sorted(used)), :] = np.nan
    return resample_angles(
        angles, fs_in_hz=fs_in_hz, fs_out_hz=fs_hz, method="linear" if method == "slerp" else method
    )


def _offset_sum(motion: BvhMotion, top: str, joint: str) -> np.ndarray:
    total = np.zeros(3)
    for name in chain(motion, top, joint):
        total += np.asarray(motion.joints[name].offset)
    return total


def bvh_segments(motion: BvhMotion, names: JointNames, *, length_unit_m: float) -> dict:
    """Segment lengths (m) and the shoulder in the thorax frame, from the T-pose OFFSETs."""

    def length(name: str) -> float:
        return float(np.linalg.norm(motion.joints[name].offset) * length_unit_m)

    out: dict[str, Any] = {
        "upper_arm_m": length(names.forearm),
        "shoulder": [
            float(v)
            for v in BVH_TO_THORAX
            @ _offset_sum(motion, names.trunk, names.upper_arm)
            * length_unit_m
        ],
    }
    if motion.has_joint(names.hand):
        out["forearm_m"] = length(names.hand)
        tip = names.fingertip if names.fingertip and motion.has_joint(names.fingertip) else None
        end = motion.joints[tip or names.hand].end_site
        vector = _offset_sum(motion, names.hand, tip) if tip else np.zeros(3)
        vector = vector + (np.asarray(end) if end is not None else 0.0)
        if np.linalg.norm(vector) > 0:
            out["hand_m"] = float(np.linalg.norm(vector) * length_unit_m)
    return out


def _nominal_rate(frame_time_s: float, fs_hz: float) -> float:
    """The file's rate; a frame time that is ``1 / fs_hz`` printed to 6 decimals (0.008333)
    counts as the pipeline rate itself (no resampling for a rounding)."""
    return fs_hz if abs(frame_time_s - 1.0 / fs_hz) <= 1e-6 else 1.0 / frame_time_s


def load_recording(path: str | os.PathLike, /, **options: Any) -> pd.DataFrame:
    """Read a recording into the canonical frame: ``time_s`` and SPEC §2 angle columns.

    Options (all keyword, defaults in brackets): ``fs_hz`` pipeline rate [120];
    ``resample`` ``poly`` | ``linear`` | ``slerp`` [poly]; joint names
    ``trunk_joint`` [Spine3], ``upper_arm_joint`` [RightArm], ``forearm_joint``
    [RightForeArm], ``hand_joint`` [RightHand], ``head_joint`` [Head, None = no head],
    ``fingertip_joint`` [RightHandMiddle3]; ``length_unit_m`` of BVH offsets [0.01];
    ``parents`` joint -> parent for a CSV of another skeleton [Perception Neuron];
    ``columns`` to keep [all the file provides]; ``check_arm_side`` that a BVH's upper arm
    sits on the body's right in the rest pose [True]. The plain CSV must already be at
    ``fs_hz``; BVH and Axis Neuron CSV exports are resampled to it. ``DataFrame.attrs``
    carries ``format``, ``source_fs_hz`` and, for BVH, ``segments`` (lengths in metres).
    A ``column_map`` declares another lab's joint-angle CSV (``io.mapped``; with
    ``angle_unit`` deg | rad [deg] and either ``time_column`` or ``source_fs_hz``); it is
    resampled like BVH. The options of other formats are ignored for it.
    """
    _check_options(options)
    path = Path(path)
    fs_hz = float(options.get("fs_hz", 120.0))
    kind = recording_format(path, column_map=options.get("column_map"))
    if kind == "mapped":
        df = _mapped(path, options, fs_hz)
    elif kind == "plain":
        df = read_plain_csv(path)
        check_plain_rate(path, df, fs_hz)
        df.attrs |= {"format": "plain", "source_fs_hz": fs_hz}
    else:
        source: BvhMotion | AxisCsv
        if kind == "bvh":
            source = read_bvh(path)
            fs_in = _nominal_rate(source.frame_time_s, fs_hz)
        else:
            source = read_axis_csv(path, parents=options.get("parents"))
            fs_in = _nominal_rate(1.0 / frame_rate_hz(source), fs_hz)
        names = _check_joints(path, source, _joint_names(options))
        if isinstance(source, BvhMotion) and options.get("check_arm_side", True):
            check_arm_side(path, source.joints, names)
        df = _angles(
            source, names, fs_in_hz=fs_in, fs_hz=fs_hz, method=options.get("resample", "poly")
        )
        df.attrs |= {"format": kind, "source_fs_hz": fs_in}
        if isinstance(source, BvhMotion):
            unit = float(options.get("length_unit_m", 0.01))
            df.attrs["segments"] = bvh_segments(source, names, length_unit_m=unit)
    keep = options.get("columns")
    if keep is not None:
        df = df[["time_s"] + [c for c in df.columns if c in keep]]
    return df


def _mapped(path: Path, options: dict[str, Any], fs_hz: float) -> pd.DataFrame:
    """A mapped joint-angle CSV resampled to ``fs_hz``; times from its first frame's."""
    angles, fs_in, t0 = read_mapped_csv(
        path,
        column_map=options["column_map"],
        angle_unit=options.get("angle_unit", "deg"),
        time_column=options.get("time_column"),
        source_fs_hz=options.get("source_fs_hz"),
    )
    fs_in = _nominal_rate(1.0 / fs_in, fs_hz)
    method = options.get("resample", "poly")
    df = resample_angles(
        angles, fs_in_hz=fs_in, fs_out_hz=fs_hz, method="linear" if method == "slerp" else method
    )
    df["time_s"] += t0
    df.attrs |= {"format": "mapped", "source_fs_hz": fs_in}
    return df


def available_columns(path: str | os.PathLike, /, **options: Any) -> list[str]:
    """The SPEC §2 angle columns a recording can provide, read cheaply (header/hierarchy)."""
    _check_options(options)
    path = Path(path)
    kind = recording_format(path, column_map=options.get("column_map"))
    if kind == "mapped":
        return mapped_columns(
            path, column_map=options["column_map"], time_column=options.get("time_column")
        )
    if kind == "plain":
        return [c for c in header_columns(path) if c in ANGLE_COLUMNS]
    names = _joint_names(options)
    joints = read_hierarchy(path) if kind == "bvh" else {}
    if kind == "bvh":
        present = set(joints)
    else:
        cols = [c for c in header_columns(path)]
        present = {c.split("-")[0].split(":")[-1].strip() for c in cols}
    if not all(j in present for j in names.required()):
        return []
    if joints and options.get("check_arm_side", True):
        check_arm_side(path, joints, names)
    out = list(SHOULDER + ELBOW)
    return out + list(HEAD) if names.head in present else out
