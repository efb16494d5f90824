"""Sanity report of reaching recordings against published human movement properties.

Fingertip paths come from forward kinematics (``synergy_elbow.kinematics``) of low-passed
angles, so the metrics apply to any recording with elbow columns (synthetic or imported).
The outward reach of each movement runs between the crossings of ``threshold`` x its peak
fingertip speed around that peak.
"""

from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy.signal import butter, sosfiltfilt

from synergy_elbow.angles import ARM_ANGLES
from synergy_elbow.kinematics import ArmSegments, FloatArray, fingertip
from synergy_elbow.plumbing.tables import to_markdown

METRICS = ("duration_s", "peak_speed_m_s", "peak_mean_ratio", "path_ratio", "max_deviation_ratio")


def segments_from_meta(meta: dict) -> ArmSegments:
    """Arm segments from a recording's ``meta['segments']``."""
    seg = meta["segments"]
    return ArmSegments(
        float(seg["upper_arm_m"]),
        float(seg["forearm_m"]),
        float(seg["hand_m"]),
        shoulder=tuple(float(v) for v in seg["shoulder"]),
    )


def fingertip_speed(
    samples: pd.DataFrame, meta: dict, *, cutoff_hz: float | None = 6.0
) -> tuple[FloatArray, FloatArray]:
    """Fingertip positions (N, 3) in m and speed (N,) in m/s of low-passed angles."""
    missing = [c for c in ARM_ANGLES if c not in samples]
    if missing:
        raise ValueError(f"movement metrics need elbow and shoulder columns; missing {missing}")
    fs = float(meta["fs_hz"])
    angles = {c: samples[c].to_numpy(float) for c in ARM_ANGLES}
    if cutoff_hz is not None:  # None: the angles are filtered already (pipeline movements)
        sos = butter(4, cutoff_hz, fs=fs, output="sos")
        angles = {c: sosfiltfilt(sos, v) for c, v in angles.items()}
    pos = fingertip(angles, segments_from_meta(meta))
    speed = np.linalg.norm(np.gradient(pos, 1.0 / fs, axis=0), axis=1)
    return pos, speed


def reach_window(
    speed: FloatArray, pos: FloatArray, i0: int, i1: int, *, threshold: float
) -> tuple[int, int, int]:
    """Start, peak and end sample of the outward reach inside one movement [i0, i1)."""
    far = i0 + int(np.argmax(np.linalg.norm(pos[i0:i1] - pos[i0], axis=1)))
    peak = i0 + int(np.argmax(speed[i0 : far + 1]))
    limit = threshold * speed[peak]
    below_before = np.nonzero(speed[i0:peak] < limit)[0]
    start = i0 + int(below_before[-1]) if len(below_before) else i0
    below_after = np.nonzero(speed[peak : far + 1] < limit)[0]
    end = peak + int(below_after[0]) if len(below_after) else far
    return start, peak, end


def _reach_metrics(
    pos: FloatArray, speed: FloatArray, start: int, peak: int, end: int, fs: float
) -> dict[str, float]:
    path = pos[start : end + 1]
    chord = path[-1] - path[0]
    dist = float(np.linalg.norm(chord))
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    duration = (end - start) / fs
    unit = chord / dist if dist > 0 else chord
    rel = path - path[0]
    perp = rel - np.outer(rel @ unit, unit)
    return {
        "duration_s": duration,
        "distance_m": dist,
        "peak_speed_m_s": float(speed[peak]),
        "peak_mean_ratio": float(speed[peak] * duration / length) if length > 0 else np.nan,
        "path_ratio": length / dist if dist > 0 else np.nan,
        "max_deviation_ratio": float(np.linalg.norm(perp, axis=1).max() / dist)
        if dist > 0
        else np.nan,
    }


def movement_metrics(
    samples: pd.DataFrame,
    boundaries: pd.DataFrame,
    meta: dict,
    *,
    cutoff_hz: float | None = 6.0,
    threshold: float = 0.10,
    track: tuple[FloatArray, FloatArray] | None = None,
) -> pd.DataFrame:
    """One row per movement: outward-reach duration, peak speed, shape and straightness.

    ``boundaries`` needs ``onset_s`` and ``offset_s`` (rest -> target -> rest); ``target``
    and ``repetition`` are carried over when present. Joint ranges within each movement are
    added as ``range_<angle>_deg``. ``cutoff_hz=None`` skips the low-pass (already filtered
    angles); ``track`` passes a precomputed :func:`fingertip_speed` result.
    """
    pos, speed = track or fingertip_speed(samples, meta, cutoff_hz=cutoff_hz)
    fs = float(meta["fs_hz"])
    t = samples["time_s"].to_numpy(float)
    rows = []
    for k, b in enumerate(boundaries.itertuples(index=False)):
        i0, i1 = (int(np.searchsorted(t, v)) for v in (b.onset_s, b.offset_s))
        if i1 - i0 < 3:
            continue
        start, peak, end = reach_window(speed, pos, i0, i1, threshold=threshold)
        row = {"movement": k, "onset_s": float(b.onset_s), "offset_s": float(b.offset_s)}
        row |= {
            c: int(v) if pd.notna(v := getattr(b, c)) else np.nan
            for c in ("target", "repetition")
            if hasattr(b, c)
        }
        row |= _reach_metrics(pos, speed, start, peak, end, fs)
        row |= {
            f"range_{c}_deg": float(np.ptp(samples[c].to_numpy()[i0:i1]))
            for c in samples.columns
            if c != "time_s"
        }
        rows.append(row)
    keys = {k: meta.get(k) for k in ("protocol", "subject", "session")}
    return pd.DataFrame(rows).assign(**keys)


def recording_ranges(samples: pd.DataFrame) -> pd.DataFrame:
    """Per angle of one recording: min, max and range, deg."""
    angles = [c for c in samples.columns if c != "time_s"]
    data = samples[angles]
    return pd.DataFrame(
        {
            "angle": angles,
            "min_deg": data.min().to_numpy(),
            "max_deg": data.max().to_numpy(),
            "range_deg": (data.max() - data.min()).to_numpy(),
        }
    )


def speed_profiles(
    samples: pd.DataFrame,
    boundaries: pd.DataFrame,
    meta: dict,
    *,
    n_points: int = 101,
    cutoff_hz: float | None = 6.0,
    threshold: float = 0.10,
    track: tuple[FloatArray, FloatArray] | None = None,
) -> pd.DataFrame:
    """Long table of outward-reach speed / peak speed on a 0..1 time base per movement."""
    pos, speed = track or fingertip_speed(samples, meta, cutoff_hz=cutoff_hz)
    t = samples["time_s"].to_numpy(float)
    phase = np.linspace(0.0, 1.0, n_points)
    frames = []
    for k, b in enumerate(boundaries.itertuples(index=False)):
        i0, i1 = (int(np.searchsorted(t, v)) for v in (b.onset_s, b.offset_s))
        if i1 - i0 < 3:
            continue
        start, peak, end = reach_window(speed, pos, i0, i1, threshold=threshold)
        seg = speed[start : end + 1] / speed[peak]
        norm = np.interp(phase, np.linspace(0.0, 1.0, len(seg)), seg)
        frames.append(pd.DataFrame({"movement": k, "phase": phase, "speed_norm": norm}))
    return pd.concat(frames, ignore_index=True)


def minimum_jerk_window(threshold: float) -> float:
    """Normalised time at which minimum-jerk speed first reaches ``threshold`` x peak."""
    # v / v_peak = 16 tau^2 (1 - tau)^2 for the minimum-jerk profile.
    q = np.sqrt(threshold) / 4.0
    return float((1.0 - np.sqrt(1.0 - 4.0 * q)) / 2.0)


def minimum_jerk_speed(phase: FloatArray, *, threshold: float = 0.10) -> FloatArray:
    """Minimum-jerk speed / peak on the same thresholded 0..1 window as the metrics."""
    t0 = minimum_jerk_window(threshold)
    tau = t0 + np.asarray(phase, float) * (1.0 - 2.0 * t0)
    return 16.0 * tau**2 * (1.0 - tau) ** 2


def minimum_jerk_peak_mean(threshold: float = 0.10) -> float:
    """Peak / mean speed of minimum jerk over the thresholded window (1.875 at 0)."""
    t0 = minimum_jerk_window(threshold)
    covered = 1.0 - 2.0 * (10 * t0**3 - 15 * t0**4 + 6 * t0**5)
    return 1.875 * (1.0 - 2.0 * t0) / covered


_FH = "Flash & Hogan 1985, J Neurosci 5:1688 (minimum-jerk model)"
_MORASSO = "Morasso 1981, Exp Brain Res 42:223 (roughly straight hand paths)"
_AH = "Atkeson & Hollerbach 1985, J Neurosci 5:2318 (natural-speed reaches)"
_AAOS = "AAOS normal ROM (Greene & Heckman 1994); cf. Soucie et al. 2011, Haemophilia 17:500"


def published_reference(*, threshold: float = 0.10) -> pd.DataFrame:
    """Approximate typical human values with their sources (metric, low, high, unit, ...).

    Ranges marked approx. are broad typical ranges consistent with the cited work, not
    numbers copied from a table; ``peak_mean_ratio`` is the minimum-jerk value on the same
    thresholded window as :func:`movement_metrics` (1.875 over the whole movement).
    """
    mj = minimum_jerk_peak_mean(threshold)
    rows = [
        ("duration_s", 0.4, 1.0, "s", _AH, "approx.; 20-40 cm reaches at natural speed"),
        ("peak_speed_m_s", 0.5, 1.5, "m/s", _AH, "approx.; grows with distance"),
        (
            "peak_mean_ratio",
            mj,
            mj,
            "-",
            _FH,
            f"minimum jerk on the {threshold:.0%}-of-peak window; 1.875 over the whole movement",
        ),
        ("peak_mean_ratio_whole", 1.875, 1.875, "-", _FH, "minimum jerk, exact"),
        ("path_ratio", 1.0, 1.1, "-", _MORASSO, "approx.; path length / straight distance"),
        (
            "max_deviation_ratio",
            0.0,
            0.1,
            "-",
            _MORASSO,
            "approx.; max perpendicular deviation / distance, a few % typical",
        ),
        ("rom_sh_x_deg", -90.0, 70.0, "deg", _AAOS, "approx.; external (-) / internal (+)"),
        ("rom_sh_y_deg", -60.0, 180.0, "deg", _AAOS, "approx.; extension (-) / flexion (+)"),
        (
            "rom_sh_z_deg",
            -45.0,
            180.0,
            "deg",
            _AAOS,
            "approx.; adduction across the body (-) / abduction (+)",
        ),
        ("rom_el_x_deg", -80.0, 80.0, "deg", _AAOS, "approx.; supination (-) / pronation (+)"),
        ("rom_el_y_deg", 0.0, 150.0, "deg", _AAOS, "approx.; elbow flexion"),
    ]
    return pd.DataFrame(rows, columns=["metric", "low", "high", "unit", "source", "note"])


def _recording_metrics(movements: pd.DataFrame, meta: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Metrics and speed profiles of one recording from its detected movements."""
    samples = movements.assign(time_s=movements["onset_s"] + movements["time_s"])
    keys = {k: (k, "first") for k in ("target", "repetition") if k in samples.columns}
    bounds = samples.groupby("movement").agg(
        onset_s=("time_s", "min"), offset_s=("time_s", "max"), **keys
    )
    columns = ["time_s", *[c for c in samples.columns if c[:3] in ("sh_", "el_", "hd_")]]
    samples = samples[columns].reset_index(drop=True)
    bounds = bounds.reset_index()
    # The movements are the pipeline's filtered ones: no second low-pass, one FK for both.
    # Speed per movement: consecutive movements need not be contiguous in time, and a
    # derivative across the gap between them made a spurious peak at a movement's start.
    parts = [
        fingertip_speed(samples.iloc[idx], meta, cutoff_hz=None)
        for idx in samples.groupby(movements["movement"].to_numpy(), sort=False).indices.values()
    ]
    track = (np.concatenate([p for p, _ in parts]), np.concatenate([v for _, v in parts]))
    return (
        movement_metrics(samples, bounds, meta, track=track),
        speed_profiles(samples, bounds, meta, track=track),
    )


def cohort_metrics(
    recordings: Iterable[pd.DataFrame],
    metas: Mapping[tuple[str, str, str], dict],
    *,
    fs_hz: float,
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Reach metrics, joint angles and speed profiles of every recording's detected
    movements (``movements`` tables at the pipeline's rate ``fs_hz``, whatever rate the
    recording's metadata gives; ``metas`` by protocol, subject and session). A recording
    whose metadata has no anthropometry (``segments``) gives angles only: no fingertip, no
    hand-space metrics. Profiles' movement numbers are made unique."""
    frames, angles, profiles = [], [], []
    for movements in recordings:
        key = tuple(movements[["protocol", "subject", "session"]].iloc[0])
        angles.append(movements.filter(regex=r"^(sh|el)_"))
        meta = metas.get(key, {})
        if "segments" not in meta:
            continue
        metrics, profile = _recording_metrics(movements, {**meta, "fs_hz": fs_hz})
        profiles.append(profile.assign(movement=profile["movement"] + 10_000 * len(profiles)))
        frames.append(metrics.assign(protocol=key[0], subject=key[1], session=key[2]))
    return (
        pd.concat(frames, ignore_index=True),
        pd.concat(angles, ignore_index=True),
        pd.concat(profiles),
    )


def report_markdown(
    summary: pd.DataFrame,
    ranges: pd.DataFrame,
    reference: pd.DataFrame,
    without_elbow: Mapping[str, str],
) -> str:
    """The cohort sanity report: the movements' kinematics, joint ranges, published values
    and the subjects left out of every elbow model (and why)."""
    lines = [f"- {who}: {why}" for who, why in sorted(without_elbow.items())] or ["- none"]
    return (
        "# Cohort sanity report\n\nKinematics of every able-bodied movement (outward reach)\n\n"
        + to_markdown(summary)
        + "\n## Joint ranges over all movements\n\n"
        + to_markdown(ranges)
        + "\n## Published values\n\n"
        + to_markdown(reference)
        + "\n## Subjects without elbow angles (treated as amputees)\n\n"
        + "\n".join(lines)
        + "\n"
    )


def summarise(metrics: pd.DataFrame, reference: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per metric: cohort median, 5th and 95th percentile beside the reference range."""
    ref = (published_reference() if reference is None else reference).set_index("metric")
    rows = []
    for m in METRICS:
        values = metrics[m].dropna().to_numpy(float)
        rows.append(
            {
                "metric": m,
                "n": len(values),
                "median": float(np.median(values)),
                "p5": float(np.percentile(values, 5)),
                "p95": float(np.percentile(values, 95)),
                "ref_low": float(ref.loc[m, "low"]),
                "ref_high": float(ref.loc[m, "high"]),
                "source": ref.loc[m, "source"],
            }
        )
    return pd.DataFrame(rows)


def plot_sanity(
    metrics: pd.DataFrame,
    reference: pd.DataFrame,
    path: str | Path,
    *,
    profiles: pd.DataFrame | None = None,
    threshold: float = 0.10,
) -> Path:
    """Six-panel figure: metric histograms with the reference range shaded, speed profile."""
    ref = reference.set_index("metric")
    fig = Figure(figsize=(12, 7))  # Agg canvas, no pyplot state
    axes = fig.subplots(2, 3)
    for ax, m in zip(axes.flat, METRICS, strict=False):
        ax.hist(metrics[m].dropna(), bins=30, color="0.4")
        lo, hi = float(ref.loc[m, "low"]), float(ref.loc[m, "high"])
        if hi > lo:
            ax.axvspan(lo, hi, color="tab:green", alpha=0.2, label="reference (approx.)")
        else:
            ax.axvline(lo, color="tab:green", label="minimum jerk")
        ax.set_xlabel(m)
        ax.legend(fontsize=7)
    _plot_profiles(axes.flat[5], profiles, threshold)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    return out


def _plot_profiles(ax: Axes, profiles: pd.DataFrame | None, threshold: float) -> None:
    phase = np.linspace(0.0, 1.0, 101)
    if profiles is not None and len(profiles):
        for _, grp in list(profiles.groupby("movement"))[:20]:
            ax.plot(grp["phase"], grp["speed_norm"], color="0.6", lw=0.7)
        mean = profiles.groupby("phase")["speed_norm"].mean()
        ax.plot(mean.index, mean.to_numpy(), color="k", label="recordings (mean)")
    ax.plot(
        phase,
        minimum_jerk_speed(phase, threshold=threshold),
        "--",
        color="tab:red",
        label="minimum jerk",
    )
    ax.set_xlabel("normalised time (-)")
    ax.set_ylabel("speed / peak (-)")
    ax.legend(fontsize=7)


def joint_range_summary(
    samples: pd.DataFrame, reference: pd.DataFrame | None = None
) -> pd.DataFrame:
    """Per arm angle: the cohort's 1st and 99th percentile (deg) beside the normal ROM."""
    ref = (published_reference() if reference is None else reference).set_index("metric")
    rows = []
    for angle in [c for c in samples.columns if c[:3] in ("sh_", "el_")]:
        values = samples[angle].dropna().to_numpy(float)
        key = f"rom_{angle}_deg"
        low, high = float(np.percentile(values, 1)), float(np.percentile(values, 99))
        rom_low, rom_high = float(ref.loc[key, "low"]), float(ref.loc[key, "high"])
        rows.append(
            {
                "angle": angle,
                "cohort_p1_deg": low,
                "cohort_p99_deg": high,
                "rom_low_deg": rom_low,
                "rom_high_deg": rom_high,
                "within_rom": bool(rom_low <= low and high <= rom_high),
                "source": ref.loc[key, "source"],
            }
        )
    return pd.DataFrame(rows)
