"""One recording to its movements (SPEC §4, the ``preprocess_recording`` rule): read it in
any format, check it, low-pass filter it, segment it into movements and, where no cues
were recorded, find each movement's target from where the fingertip turned round."""

import logging
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from synergy_elbow.angles import ELBOW
from synergy_elbow.io import load_recording, read_events, read_meta
from synergy_elbow.io.folder import load_options
from synergy_elbow.io.plain import check_cue_times
from synergy_elbow.io.sidecar import check_sidecar_rate
from synergy_elbow.preprocess import butterworth_lowpass, check_recording, segment_recording
from synergy_elbow.slices import PreprocessRecordingSlice
from synergy_elbow.targets import assign_targets

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Preprocessed:
    """A recording's movements and what the importer found."""

    movements: pd.DataFrame
    format: str | None
    """The file format the importer read."""
    duration_s: float
    """The recording's last time stamp, s."""


def _targets(
    movements: pd.DataFrame, meta: Mapping[str, Any], segments: Any, max_distance_m: float | None
) -> pd.DataFrame:
    """Without cues: targets from the fingertip's reach end, when the metadata places them."""
    if "targets" not in meta or not all(c in movements.columns for c in ELBOW):
        log.info("no cue events and no target positions: targets left NA")
        return movements
    meta = {**meta, "segments": meta.get("segments", segments)}
    return assign_targets(movements, meta, max_distance_m=max_distance_m)


def _events(
    path: str | None, clean: pd.DataFrame, *, targets: Collection[int], source: str
) -> pd.DataFrame | None:
    """The cue events of a checked recording, each cue inside its time span."""
    if not path:
        return None
    events = read_events(path, targets=targets)
    if events is not None:
        span = (float(clean["time_s"].iloc[0]), float(clean["time_s"].iloc[-1]))
        check_cue_times(path, events, time_s=span, source=source)
    return events


def preprocess_recording(
    source: str,
    *,
    keys: Mapping[str, str],
    cfg: PreprocessRecordingSlice,
    importer: Mapping[str, Any],
    required: Sequence[str],
    targets: Collection[int],
    events_path: str | None = None,
    meta_path: str | None = None,
) -> Preprocessed:
    """The movements of the recording ``source``: ``cfg`` is the rule's ``preprocess``
    config slice, ``importer`` the ``data.importer`` slice, ``required`` the columns the
    recording must have, ``targets`` the protocol's target numbers (the only ones cue
    events and the sidecar's ``targets`` may name). With ``events_path`` (cue events) the
    movements are cut at the cues; with a sidecar ``meta_path`` its rate is checked against
    the time stamps, an amputee's elbow columns are dropped and, without cues, targets are
    placed. ``keys`` (protocol, subject, session) become the first columns."""
    meta = read_meta(meta_path, targets=targets) if meta_path else {}
    raw = load_recording(source, fs_hz=cfg.fs_hz, **load_options(importer))
    if meta:
        check_sidecar_rate(
            meta, meta_path=meta_path, source=source, data_rate_hz=raw.attrs["source_fs_hz"]
        )
    if meta.get("amputee", False):
        raw = raw.drop(columns=[c for c in ELBOW if c in raw.columns])
    clean = check_recording(
        raw,
        source=source,
        fs_hz=cfg.fs_hz,
        max_gap_s=cfg.max_gap_s,
        min_duration_s=cfg.min_duration_s,
        required=list(required),
    )
    filtered = butterworth_lowpass(clean, fs_hz=cfg.fs_hz, **cfg.filter.model_dump())
    events = _events(events_path, clean, targets=targets, source=source)
    movements = segment_recording(
        filtered, events, source=source, fs_hz=cfg.fs_hz, **cfg.segment.model_dump()
    )
    if events is None:
        segments = raw.attrs.get("segments", {})
        movements = _targets(movements, meta, segments, importer.get("max_target_distance_m"))
    for i, (key, value) in enumerate(keys.items()):
        movements.insert(i, key, value)
    return Preprocessed(movements, raw.attrs.get("format"), float(raw["time_s"].iloc[-1]))
