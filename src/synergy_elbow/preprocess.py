"""Preprocessing of joint-angle recordings (SPEC §4): check, filter, segment, average, scale.

The steps compose; the order and the decisions behind it are in ``docs/preprocessing.md``.
In short: check the continuous recording (gaps, constant channels, sample clock), low-pass it
once at its true rate with a zero-phase Butterworth, segment it into movements, time-normalise
and average the repetitions per target, then scale each angle to [-1, +1] with a scaling
fitted on the training data and kept so that predictions return to degrees.

Data are positional, knobs keyword-only with their unit in the name. Angles are in degrees,
times in seconds.
"""

import itertools
from collections.abc import Mapping, Sequence
from typing import TypeVar

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy import signal

from synergy_elbow.angles import ANGLE_COLUMNS, ARM_ANGLES, EVENT_COLUMNS

FloatArray = NDArray[np.float64]
Bout = tuple[int, int]
SignalT = TypeVar("SignalT", np.ndarray, pd.DataFrame)

"""The SPEC §2 angle columns, in their canonical order."""

TIME = "time_s"
SCALING_COLUMNS = ("column", "center_deg", "half_range_deg")
CONSTANT_PTP_DEG = 1e-6
CLOCK_TOLERANCE = 0.05  # relative; a median step off by more means the wrong fs_hz


class PreprocessError(ValueError):
    """A recording or an argument that preprocessing cannot use; the message names both."""


def angle_columns(table: pd.DataFrame) -> list[str]:
    """The SPEC §2 angle columns present in ``table``, in canonical order."""
    return [c for c in ANGLE_COLUMNS if c in table.columns]


# --- filtering -------------------------------------------------------------------------------


def butter_sos(*, cutoff_hz: float, order: int, fs_hz: float) -> FloatArray:
    """The Butterworth low-pass design as second-order sections (checked arguments)."""
    if fs_hz <= 0:
        raise PreprocessError(f"butterworth_lowpass: fs_hz must be > 0, got {fs_hz}")
    if not 0 < cutoff_hz < fs_hz / 2:
        raise PreprocessError(
            f"butterworth_lowpass: cutoff_hz must lie in (0, fs_hz/2 = {fs_hz / 2}), "
            f"got {cutoff_hz}"
        )
    if int(order) != order or order < 1:
        raise PreprocessError(f"butterworth_lowpass: order must be an integer >= 1, got {order}")
    return signal.butter(int(order), cutoff_hz, btype="low", output="sos", fs=fs_hz)


def _sosfiltfilt_padlen(sos: FloatArray) -> int:
    # scipy's default for sosfiltfilt, written out so the error can say how many are needed
    n_zeros = min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * (2 * len(sos) + 1 - n_zeros)


def _filter_array(values: FloatArray, sos: FloatArray, zero_phase: bool, what: str) -> FloatArray:
    if values.ndim not in (1, 2):
        raise PreprocessError(f"butterworth_lowpass: {what} must be 1-D or 2-D")
    if not np.all(np.isfinite(values)):
        raise PreprocessError(
            f"butterworth_lowpass: {what} contains NaN or inf; run check_recording first"
        )
    if not zero_phase:
        zi = signal.sosfilt_zi(sos)
        zi = zi.reshape(zi.shape + (1,) * (values.ndim - 1)) * values[:1]
        return signal.sosfilt(sos, values, axis=0, zi=zi)[0]
    padlen = _sosfiltfilt_padlen(sos)
    if values.shape[0] <= padlen:
        raise PreprocessError(
            f"butterworth_lowpass: {what} has {values.shape[0]} samples; the zero-phase filter "
            f"needs more than {padlen} for its edge padding"
        )
    return signal.sosfiltfilt(sos, values, axis=0, padlen=padlen)


def butterworth_lowpass(
    data: SignalT, /, *, cutoff_hz: float, order: int, fs_hz: float, zero_phase: bool = True
) -> SignalT:
    """Butterworth low-pass along axis 0 (time), as second-order sections.

    ``zero_phase=True`` runs the filter forward and backward (``sosfiltfilt``): no phase lag,
    the magnitude response squared, so the gain at ``cutoff_hz`` is 0.5 (-6 dB) and the
    effective order doubles. ``zero_phase=False`` is the causal filter (``sosfilt``, gain
    1/sqrt(2) at the cut-off), its state initialised to the steady state of the first sample
    (no start-up transient from rest), as the live path's ``realtime.live.CausalLowpass``.
    A DataFrame keeps its index and columns; its ``time_s`` column passes through and every
    other column (numeric) is filtered.
    """
    sos = butter_sos(cutoff_hz=cutoff_hz, order=order, fs_hz=fs_hz)
    if isinstance(data, pd.DataFrame):
        cols = [c for c in data.columns if c != TIME]
        bad = [c for c in cols if not pd.api.types.is_numeric_dtype(data[c])]
        if bad:
            raise PreprocessError(f"butterworth_lowpass: non-numeric columns {bad}")
        out = data.copy()
        if cols:
            values = data[cols].to_numpy(dtype=float)
            out[cols] = _filter_array(values, sos, zero_phase, f"columns {cols}")
        return out
    values = np.asarray(data, dtype=float)
    return _filter_array(values, sos, zero_phase, "data")


# --- recording checks ------------------------------------------------------------------------


def _nan_runs(mask: NDArray[np.bool_]) -> list[Bout]:
    """[start, stop) index pairs of the True runs of a boolean vector."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _check_clock(time: FloatArray, source: str, fs_hz: float) -> None:
    if time.size < 2 or not np.all(np.isfinite(time)):
        raise PreprocessError(f"{source}: time_s must hold at least 2 finite values")
    steps = np.diff(time)
    if np.any(steps <= 0):
        at = time[int(np.argmax(steps <= 0))]
        raise PreprocessError(f"{source}: time_s is not strictly increasing at {at:.3f} s")
    median_hz = 1.0 / float(np.median(steps))
    if abs(median_hz / fs_hz - 1.0) > CLOCK_TOLERANCE:
        raise PreprocessError(
            f"{source}: time_s runs at {median_hz:.2f} Hz, expected fs_hz = {fs_hz} Hz"
        )
    if np.any(steps > 1.5 / fs_hz):
        at = time[int(np.argmax(steps > 1.5 / fs_hz))]
        raise PreprocessError(f"{source}: frames missing from time_s after {at:.3f} s")


def _fill_column(
    time: FloatArray,
    values: FloatArray,
    *,
    source: str,
    column: str,
    max_gap_s: float,
    fs_hz: float,
) -> FloatArray:
    missing = np.isnan(values)
    if missing.all():
        raise PreprocessError(f"{source}: column {column} is entirely NaN")
    for start, stop in _nan_runs(missing):
        if (stop - start) / fs_hz > max_gap_s:
            raise PreprocessError(
                f"{source}: column {column} has a gap of {(stop - start) / fs_hz:.3f} s "
                f"(> max_gap_s = {max_gap_s} s) starting at {time[start]:.3f} s"
            )
    # np.interp holds the end values outside the known points: edges filled by nearest
    return np.interp(time, time[~missing], values[~missing])


def check_recording(
    samples: pd.DataFrame,
    /,
    *,
    source: str,
    fs_hz: float,
    max_gap_s: float,
    min_duration_s: float,
    required: Sequence[str] = (),
) -> pd.DataFrame:
    """Validate a raw recording and return a cleaned copy (index reset).

    ``required``: angle columns the recording must have (a missing one fails naming it).

    Checks the sample clock, fills NaN gaps of at most ``max_gap_s`` by linear
    interpolation (edges by the nearest value) and rejects longer gaps, all-NaN or constant
    (peak-to-peak < 1e-6 deg) angle columns and recordings shorter than ``min_duration_s``.
    """
    if TIME not in samples.columns:
        raise PreprocessError(f"{source}: no {TIME} column")
    cols = angle_columns(samples)
    if not cols:
        raise PreprocessError(f"{source}: no angle column (expected some of {ANGLE_COLUMNS})")
    missing = [c for c in required if c not in samples.columns]
    if missing:
        raise PreprocessError(
            f"{source}: no column {', '.join(missing)} (it has {', '.join(cols)}; this "
            f"subject and protocol need {', '.join(required)})"
        )
    out = samples.reset_index(drop=True).copy()
    time = out[TIME].to_numpy(dtype=float)
    _check_clock(time, source, fs_hz)
    duration = time[-1] - time[0]
    if duration < min_duration_s:
        raise PreprocessError(
            f"{source}: recording lasts {duration:.3f} s, shorter than {min_duration_s} s"
        )
    for col in cols:
        if not pd.api.types.is_numeric_dtype(out[col]):
            raise PreprocessError(f"{source}: column {col} is not numeric")
        filled = _fill_column(
            time,
            out[col].to_numpy(dtype=float),
            source=source,
            column=col,
            max_gap_s=max_gap_s,
            fs_hz=fs_hz,
        )
        if np.ptp(filled) < CONSTANT_PTP_DEG:
            raise PreprocessError(f"{source}: column {col} is constant (a dead channel?)")
        out[col] = filled
    return out


# --- movement detection and segmentation -----------------------------------------------------


def movement_speed(samples: pd.DataFrame, /, *, columns: Sequence[str], fs_hz: float) -> FloatArray:
    """Joint-space speed, deg/s: the Euclidean norm of the angle derivatives of ``columns``."""
    missing = [c for c in columns if c not in samples.columns]
    if missing or not columns:
        raise PreprocessError(f"movement_speed: missing columns {missing or 'none given'}")
    values = samples[list(columns)].to_numpy(dtype=float)
    if values.shape[0] < 2:
        raise PreprocessError("movement_speed: needs at least 2 samples")
    return np.linalg.norm(np.gradient(values, 1.0 / fs_hz, axis=0), axis=1)


def detect_movements(
    speed: FloatArray,
    /,
    *,
    fs_hz: float,
    threshold_frac: float,
    min_speed_deg_s: float,
    min_rest_s: float,
    min_duration_s: float,
) -> list[Bout]:
    """Active bouts of a speed signal as [start, stop) sample indices.

    Active where speed > max(``threshold_frac`` x peak speed, ``min_speed_deg_s``). Bouts
    apart by pauses shorter than ``min_rest_s`` are merged (the hold at the target is short,
    the rest between movements long); bouts shorter than ``min_duration_s`` are dropped.
    """
    speed = np.asarray(speed, dtype=float)
    if speed.ndim != 1 or not np.all(np.isfinite(speed)):
        raise PreprocessError("detect_movements: speed must be a finite 1-D array")
    if not 0 <= threshold_frac < 1:
        raise PreprocessError(
            f"detect_movements: threshold_frac must be in [0, 1), got {threshold_frac}"
        )
    if speed.size == 0:
        return []
    threshold = max(threshold_frac * float(speed.max()), min_speed_deg_s)
    merged: list[Bout] = []
    for start, stop in _nan_runs(speed > threshold):
        if merged and (start - merged[-1][1]) / fs_hz < min_rest_s:
            merged[-1] = (merged[-1][0], int(stop))
        else:
            merged.append((int(start), int(stop)))
    return [(a, b) for a, b in merged if (b - a) / fs_hz >= min_duration_s]


def _check_events(events: pd.DataFrame, source: str) -> pd.DataFrame:
    missing = [c for c in EVENT_COLUMNS if c not in events.columns]
    if missing:
        raise PreprocessError(f"{source}: events table lacks columns {missing}")
    if events["cue_on_s"].isna().any():
        raise PreprocessError(f"{source}: events have a missing cue_on_s")
    return events.sort_values("cue_on_s", kind="stable").reset_index(drop=True)


def _cue_movements(
    speed: FloatArray,
    events: pd.DataFrame,
    time: FloatArray,
    source: str,
    *,
    min_bout_peak_frac: float,
    **detect: float,
) -> list[tuple[Bout, object, object]]:
    """One movement per cue, detected inside its own window [cue_on, next cue_on).

    The threshold is relative to the window's own peak, so one fast movement does not hide
    a slow one. Bouts whose peak is below ``min_bout_peak_frac`` of the window's peak are
    stray motion (drift, fidgeting) and ignored, and so is a bout already active when the
    cue appears (the previous return spilling over). The movement runs from the first
    remaining bout's onset (leaving rest) to the last one's end (back at rest), so the hold
    at the target never splits it; it may end after ``cue_off_s``.
    """
    cue_on = events["cue_on_s"].to_numpy(dtype=float)
    bounds = np.searchsorted(time, np.append(cue_on, np.inf))
    found = []
    for i, (first, stop) in enumerate(itertools.pairwise(bounds)):
        window = speed[first:stop]
        bouts = detect_movements(window, **{**detect, "min_rest_s": 0.0})
        bouts = [b for b in bouts if b[0] > 0] or bouts
        if bouts:
            peak = max(window[a:b].max() for a, b in bouts)
            bouts = [(a, b) for a, b in bouts if window[a:b].max() >= min_bout_peak_frac * peak]
        if not bouts:
            end = time[stop - 1] if stop > first else cue_on[i]
            raise PreprocessError(
                f"{source}: no movement detected in the cue window {cue_on[i]:.3f}-{end:.3f} s"
            )
        bout = (first + bouts[0][0], first + bouts[-1][1])
        found.append((bout, events.at[i, "target"], events.at[i, "repetition"]))
    return found


def _movement_rows(
    samples: pd.DataFrame,
    bout: Bout,
    pad: int,
    cols: list[str],
    index: int,
    target: object,
    repetition: object,
) -> pd.DataFrame:
    start, stop = max(bout[0] - pad, 0), min(bout[1] + pad, len(samples))
    time = samples[TIME].to_numpy(dtype=float)
    onset = time[bout[0]]
    part = {
        "movement": np.full(stop - start, index, dtype=np.int64),
        "target": pd.array([target] * (stop - start), dtype="Int64"),
        "repetition": pd.array([repetition] * (stop - start), dtype="Int64"),
        "sample": np.arange(stop - start, dtype=np.int64),
        TIME: time[start:stop] - onset,
        "onset_s": np.full(stop - start, onset),
    }
    part |= {c: samples[c].to_numpy(dtype=float)[start:stop] for c in cols}
    return pd.DataFrame(part)


def segment_recording(
    samples: pd.DataFrame,
    events: pd.DataFrame | None,
    /,
    *,
    source: str,
    fs_hz: float,
    threshold_frac: float,
    min_speed_deg_s: float,
    min_rest_s: float,
    min_duration_s: float,
    pad_s: float = 0.0,
    min_bout_peak_frac: float = 0.25,
) -> pd.DataFrame:
    """Cut a checked, filtered recording into single movements (long, one row per sample).

    Speed comes from the arm angles present (head angles only when no arm angle exists:
    the gaze moves ahead of the arm). With ``events`` every cue gets one movement, from the
    onset of the first bout starting in its window to the end of the last (the return to
    rest); without, every detected bout is a movement (target NA, repetition = its index).
    ``time_s`` counts from the movement's onset, so it is negative in the leading
    ``pad_s`` of rest.
    """
    cols = angle_columns(samples)
    if TIME not in samples.columns or not cols:
        raise PreprocessError(f"{source}: needs {TIME} and angle columns to segment")
    if pad_s < 0:
        raise PreprocessError(f"{source}: pad_s must be >= 0, got {pad_s}")
    samples = samples.reset_index(drop=True)
    if len(samples) / fs_hz < min_duration_s or len(samples) < 3:
        raise PreprocessError(f"{source}: recording too short to segment ({len(samples)} samples)")
    speed_cols = [c for c in cols if c in ARM_ANGLES] or cols
    speed = movement_speed(samples, columns=speed_cols, fs_hz=fs_hz)
    detect = {
        "fs_hz": fs_hz,
        "threshold_frac": threshold_frac,
        "min_speed_deg_s": min_speed_deg_s,
        "min_rest_s": min_rest_s,
        "min_duration_s": min_duration_s,
    }
    time = samples[TIME].to_numpy(dtype=float)
    if events is None:
        bouts = detect_movements(speed, **detect)
        if not bouts:
            raise PreprocessError(f"{source}: no movement detected")
        found = [(b, pd.NA, i) for i, b in enumerate(bouts)]
    else:
        found = _cue_movements(
            speed,
            _check_events(events, source),
            time,
            source,
            min_bout_peak_frac=min_bout_peak_frac,
            **detect,
        )
    pad = int(round(pad_s * fs_hz))
    parts = [
        _movement_rows(samples, bout, pad, cols, i, target, rep)
        for i, (bout, target, rep) in enumerate(found)
    ]
    return pd.concat(parts, ignore_index=True)


# --- time normalisation and averaging --------------------------------------------------------


def time_normalise(values: FloatArray, /, *, n_samples: int) -> FloatArray:
    """Resample a (time x columns) or 1-D array to ``n_samples`` over normalised time [0, 1]."""
    values = np.asarray(values, dtype=float)
    if values.ndim not in (1, 2) or values.shape[0] < 2:
        raise PreprocessError("time_normalise: needs a 1-D or 2-D array with >= 2 samples")
    if n_samples < 2:
        raise PreprocessError(f"time_normalise: n_samples must be >= 2, got {n_samples}")
    old = np.linspace(0.0, 1.0, values.shape[0])
    new = np.linspace(0.0, 1.0, n_samples)
    if values.ndim == 1:
        return np.interp(new, old, values)
    return np.column_stack([np.interp(new, old, v) for v in values.T])


def average_movements(movements: pd.DataFrame, /, *, n_samples: int) -> pd.DataFrame:
    """Per target, time-normalise each repetition and average (mean and population SD).

    Columns: target, sample, phase (0..1), n_repetitions, each angle column (the mean) and
    ``<col>_sd``.
    """
    cols = angle_columns(movements)
    if not cols or "movement" not in movements.columns or "target" not in movements.columns:
        raise PreprocessError("average_movements: needs movement, target and angle columns")
    if movements["target"].isna().any():
        raise PreprocessError("average_movements: movements without a target cannot be averaged")
    rows = []
    for target, group in movements.groupby("target", sort=True):
        reps = np.stack(
            [
                time_normalise(
                    m.sort_values("sample")[cols].to_numpy(dtype=float), n_samples=n_samples
                )
                for _, m in group.groupby("movement", sort=True)
            ]
        )
        table = pd.DataFrame(
            {
                "target": pd.array([target] * n_samples, dtype="Int64"),
                "sample": np.arange(n_samples, dtype=np.int64),
                "phase": np.linspace(0.0, 1.0, n_samples),
                "n_repetitions": np.full(n_samples, reps.shape[0], dtype=np.int64),
            }
        )
        table[cols] = reps.mean(axis=0)
        table[[f"{c}_sd" for c in cols]] = reps.std(axis=0)
        rows.append(table)
    return pd.concat(rows, ignore_index=True)


# --- scaling to [-1, +1] ---------------------------------------------------------------------


def fit_scaling(table: pd.DataFrame, /, *, columns: Sequence[str]) -> pd.DataFrame:
    """Per column the centre and half range (deg) that map its min to -1 and max to +1."""
    rows = []
    for col in columns:
        if col not in table.columns:
            raise PreprocessError(f"fit_scaling: missing column {col}")
        values = table[col].to_numpy(dtype=float)
        if values.size == 0 or not np.all(np.isfinite(values)):
            raise PreprocessError(f"fit_scaling: column {col} is empty or has NaN")
        lo, hi = float(values.min()), float(values.max())
        if hi - lo < CONSTANT_PTP_DEG:
            raise PreprocessError(f"fit_scaling: column {col} has a zero range")
        rows.append((col, (hi + lo) / 2, (hi - lo) / 2))
    return pd.DataFrame(rows, columns=list(SCALING_COLUMNS))


def _scaling_of(scaling: pd.DataFrame, columns: Sequence[str]) -> tuple[FloatArray, FloatArray]:
    lookup = scaling.set_index("column")
    missing = [c for c in columns if c not in lookup.index]
    if missing:
        raise PreprocessError(f"scaling: no entry for columns {missing}")
    half = lookup.loc[list(columns), "half_range_deg"].to_numpy(dtype=float)
    if np.any(half <= 0):
        raise PreprocessError("scaling: half_range_deg must be > 0")
    return lookup.loc[list(columns), "center_deg"].to_numpy(dtype=float), half


def apply_scaling(table: pd.DataFrame, scaling: pd.DataFrame, /) -> pd.DataFrame:
    """Scale the columns named in ``scaling`` that ``table`` has; other columns untouched."""
    cols = [c for c in scaling["column"] if c in table.columns]
    if not cols:
        raise PreprocessError("apply_scaling: the table has none of the scaled columns")
    center, half = _scaling_of(scaling, cols)
    out = table.copy()
    out[cols] = (table[cols].to_numpy(dtype=float) - center) / half
    return out


def invert_scaling(values: SignalT, scaling: pd.DataFrame, /, *, columns: Sequence[str]) -> SignalT:
    """Back to degrees: ``values`` a DataFrame (``columns`` inverted) or an array whose last
    axis follows ``columns`` (a 1-D array with one column is accepted)."""
    center, half = _scaling_of(scaling, columns)
    if isinstance(values, pd.DataFrame):
        out = values.copy()
        out[list(columns)] = values[list(columns)].to_numpy(dtype=float) * half + center
        return out
    array = np.asarray(values, dtype=float)
    if array.ndim == 1 and len(columns) == 1:
        return array * half[0] + center[0]
    if array.shape[-1] != len(columns):
        raise PreprocessError(
            f"invert_scaling: array has {array.shape[-1]} columns, columns names {len(columns)}"
        )
    return array * half + center


def averages_with_time(movements: pd.DataFrame, /, *, n_samples: int) -> pd.DataFrame:
    """Per-target averages (:func:`average_movements`) with ``time_s`` = phase x the
    target's mean movement duration (gives the averages a time axis)."""
    cols = ["movement", "target", "repetition", "sample", "time_s", *angle_columns(movements)]
    averages = average_movements(movements[cols], n_samples=n_samples)
    duration = movements.groupby("movement").agg(target=("target", "first"), d=("time_s", "max"))
    mean = duration.groupby("target")["d"].mean()
    averages["target"] = averages["target"].astype("int64")
    averages["time_s"] = averages["phase"] * mean.loc[averages["target"]].to_numpy()
    return averages


def subject_averages(
    movements: Mapping[str, pd.DataFrame],
    /,
    *,
    protocol: str,
    subject: str,
    train_session: str,
    n_samples: int,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One subject's per-session averages and the [-1, 1] scaling of its training session's
    averages (rule ``average_movements``); ``movements`` maps each source file to its table."""
    frames = []
    for path, table in movements.items():
        if table["target"].isna().any():
            raise PreprocessError(
                f"{path}: movements without a target label cannot be averaged "
                "per target (give cue events or target positions)"
            )
        averages = averages_with_time(table, n_samples=n_samples)
        averages.insert(0, "session", table["session"].iloc[0])
        frames.append(averages)
    averages = pd.concat(frames, ignore_index=True)
    averages.insert(0, "subject", subject)
    averages.insert(0, "protocol", protocol)
    train = averages[averages["session"] == train_session]
    if train.empty:
        raise PreprocessError(
            f"{protocol}/{subject}: no training session {train_session!r}"
            f" among {sorted(averages['session'].unique())}"
        )
    scaling = fit_scaling(train, columns=[c for c in ANGLE_COLUMNS if c in averages.columns])
    scaling.insert(0, "subject", subject)
    scaling.insert(0, "protocol", protocol)
    return averages, scaling


def averages_at_rate(
    averages: pd.DataFrame, /, *, fs_hz: float, by: Sequence[str] = ("target",)
) -> pd.DataFrame:
    """Per-target averages resampled from their ``n_samples`` normalised samples to the
    recording rate: each average over its mean duration (its last ``time_s``) at ``fs_hz``,
    so a window of frames spans the same time in training as in a recording."""
    cols = [c for c in ANGLE_COLUMNS if c in averages.columns]
    parts = []
    for _, group in averages.groupby(list(by), sort=True):
        group = group.sort_values("sample")
        n = max(int(round(float(group["time_s"].iloc[-1]) * fs_hz)) + 1, 2)
        part = pd.DataFrame({c: np.repeat(group[c].iloc[0], n) for c in group.columns})
        part[cols] = time_normalise(group[cols].to_numpy(float), n_samples=n)
        part["sample"] = np.arange(n, dtype=np.int64)
        part["phase"] = np.linspace(0.0, 1.0, n)
        part["time_s"] = np.arange(n) / fs_hz
        parts.append(part.drop(columns=[c for c in part.columns if c.endswith("_sd")]))
    return pd.concat(parts, ignore_index=True)
