"""UE_ADLdatabase angle conventions, established against its own markers (issue 27 item 3).

The database's angle files name their columns but not their axes, signs or zeros, and they
are cropped parts of the marker trials with the crop offset not recorded. This module

1. reconstructs the anatomical landmarks (greater tubercle, epicondyles, styloids), which
   only the static trials carry, in every dynamic frame from the technical clusters: the
   calibrated anatomical system technique (CAST, Cappozzo et al. 1995, Clin Biomech
   10:171), each landmark fixed in its cluster's frame in the static trial and carried by
   the cluster's least-squares rigid pose (Kabsch 1976, Acta Cryst A32:922; Soderkvist and
   Wedin 1993, J Biomech 26:1473);
2. computes elbow flexion, forearm rotation and the shoulder angles of ``docs/conventions.md``
   (thorax and humerus frames after Wu et al. 2005, J Biomech 38:981) from those landmarks;
3. finds each angle file's crop offset by matching its ``Finger Velocity`` against the
   fingertip marker's speed;
4. measures, per subject, how each database column agrees with its marker-derived angle.

Positions are mm in Vicon's lab frame (X to the subject's right, Y forward, Z up), angles
degrees. ``python -m synergy_elbow.studies.real.conventions --out DIR`` writes the tables
(``docs/real_people.md``).
"""

import argparse
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from synergy_elbow.io.ue_adl import (
    RATE_HZ,
    SPEC_MAPPING,
    load_angles,
    load_markers,
    load_static,
)
from synergy_elbow.kinematics import shoulder_angles
from synergy_elbow.preprocess import butterworth_lowpass

FloatArray = NDArray[np.float64]
Points = FloatArray
"""Positions of one point over time, shape (T, 3), mm."""

CLUSTERS = {c: tuple(f"{c}{i}" for i in range(1, 5)) for c in ("RSHO", "RUAR", "RLAR", "LSHO")}
LANDMARK_CLUSTERS = {"RGTH": "RUAR", "RLEP": "RUAR", "RMEP": "RUAR", "RSPR": "RLAR", "RSPU": "RLAR"}
"""The cluster that carries each landmark: the greater tubercle and the epicondyles lie on
the humerus (upper-arm cluster), the styloids on the radius and ulna (forearm cluster)."""
MAPPING = SPEC_MAPPING
"""SPEC §2 angle -> the database column compared with it (``io.ue_adl.SPEC_MAPPING``)."""
FINGER_SPEED_STEP_FRAMES = 2
"""``Finger Velocity`` is the fingertip's displacement over two frames (central difference,
mm), i.e. its speed in mm/s divided by 50: the gain measured by :func:`crop_table`."""


def points(trial: pd.DataFrame, marker: str) -> Points:
    """One marker's ``_X``, ``_Y``, ``_Z`` columns as an array (T, 3)."""
    return trial[[f"{marker}_{a}" for a in "XYZ"]].to_numpy(dtype=float)


def rigid_fit(reference: FloatArray, moving: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least-squares rotation ``R`` (T, 3, 3) and translation ``t`` (T, 3) with
    ``moving[k] ~ R[k] @ reference + t[k]``: the SVD solution of Kabsch (1976) for each
    frame. ``reference`` is (n, 3), ``moving`` (T, n, 3), n >= 3 non-collinear markers."""
    ref_mean = reference.mean(axis=0)
    mov_mean = moving.mean(axis=1)
    h = np.einsum("ni,tnj->tij", reference - ref_mean, moving - mov_mean[:, None, :])
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.swapaxes(vt, 1, 2) @ np.swapaxes(u, 1, 2)))
    fix = np.zeros((len(d), 3, 3))
    fix[:, 0, 0] = fix[:, 1, 1] = 1.0
    fix[:, 2, 2] = d
    rot = np.swapaxes(vt, 1, 2) @ fix @ np.swapaxes(u, 1, 2)
    return rot, mov_mean - np.einsum("tij,j->ti", rot, ref_mean)


def cluster_points(trial: pd.DataFrame, cluster: str) -> FloatArray:
    """A cluster's markers, shape (T, n, 3)."""
    return np.stack([points(trial, m) for m in CLUSTERS[cluster]], axis=1)


@dataclass(frozen=True)
class Calibration:
    """One landmark fixed in its cluster: the cluster's reference shape (n, 3) and the
    landmark (3,) in the same coordinates (the static trial's first frame)."""

    cluster: str
    reference: FloatArray
    landmark: FloatArray


def calibrate(static: pd.DataFrame, landmark: str, cluster: str) -> Calibration:
    """Express ``landmark`` in ``cluster``'s frame from a static trial (CAST calibration).

    Each static frame's cluster is fitted to the first frame's and the landmark carried back
    into it, then averaged, so a subject's sway during the static trial does not blur it.
    """
    markers = cluster_points(static, cluster)
    reference = markers[0]
    rot, shift = rigid_fit(reference, markers)
    back = np.einsum("tji,tj->ti", rot, points(static, landmark) - shift)
    return Calibration(cluster, reference, back.mean(axis=0))


def reconstruct(calibration: Calibration, trial: pd.DataFrame) -> tuple[Points, FloatArray]:
    """The landmark in every frame of a dynamic trial (T, 3) and the rigid fit's RMS marker
    residual per frame (T,), mm: how far the cluster is from rigid."""
    markers = cluster_points(trial, calibration.cluster)
    rot, shift = rigid_fit(calibration.reference, markers)
    fitted = np.einsum("tij,nj->tni", rot, calibration.reference) + shift[:, None, :]
    residual = np.sqrt(((fitted - markers) ** 2).sum(axis=2).mean(axis=1))
    return np.einsum("tij,j->ti", rot, calibration.landmark) + shift, residual


def _unit(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def elbow_flexion_deg(
    gth: Points, lep: Points, mep: Points, spr: Points, spu: Points
) -> FloatArray:
    """Angle between the upper-arm axis (greater tubercle -> epicondyle midpoint) and the
    forearm axis (epicondyle midpoint -> styloid midpoint), degrees; 0 = straight arm."""
    elbow, wrist = (lep + mep) / 2, (spr + spu) / 2
    cos = np.einsum("ti,ti->t", _unit(elbow - gth), _unit(wrist - elbow))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def forearm_rotation_deg(lep: Points, mep: Points, spr: Points, spu: Points) -> FloatArray:
    """Forearm rotation of a right arm, degrees: the styloid line (ulnar -> radial) relative
    to the epicondyle line (medial -> lateral), both projected on the plane normal to the
    forearm axis, signed right-handed about the axis pointing from the wrist to the elbow.

    0 = the two lines parallel (the anatomical position, palm forward); + pronation, so the
    neutral forearm (thumb forward with the arm hanging) reads about +90 (``el_x`` + 90).
    """
    proximal = _unit((lep + mep) / 2 - (spr + spu) / 2)

    def across(v: FloatArray) -> FloatArray:
        return _unit(v - np.einsum("ti,ti->t", v, proximal)[:, None] * proximal)

    e, s = across(lep - mep), across(spr - spu)
    sin = np.einsum("ti,ti->t", np.cross(e, s), proximal)
    return np.degrees(np.arctan2(sin, np.einsum("ti,ti->t", e, s)))


def thorax_frame(strn: Points, right: Points, left: Points) -> FloatArray:
    """Thorax axes as columns (T, 3, 3), lab coordinates, oriented as ISB's (Wu et al.
    2005: X anterior, Y superior, Z to the right) but from the only trunk markers the
    trials carry: Z from the left to the right shoulder cluster's centroid, Y normal to the
    plane of those centroids and the sternum marker (pointing up), X = Y x Z.

    Without C7, T8 or the xiphoid, Y is not the trunk's long axis: that plane tilts forward
    (``docs/real_people.md`` gives the tilt in the static trials), a near-constant offset
    of shoulder flexion, and it follows the shoulder girdles, not only the thorax.
    """
    z = _unit(right - left)
    y = _unit(np.cross(z, strn - left))
    return np.stack([np.cross(y, z), y, z], axis=-1)


def humerus_frame(gth: Points, lep: Points, mep: Points) -> FloatArray:
    """Humerus axes as columns (T, 3, 3): Y from the epicondyle midpoint to the greater
    tubercle, X normal to the plane of the three landmarks (anterior), Z = X x Y (lateral):
    Wu et al. 2005's first humerus option with the tubercle for the rotation centre."""
    y = _unit(gth - (lep + mep) / 2)
    x = _unit(np.cross(y, lep - mep))
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def marker_angles(static: pd.DataFrame, trial: pd.DataFrame) -> pd.DataFrame:
    """One dynamic trial's marker-derived angles in SPEC §2 names, degrees, per frame.

    ``el_y`` elbow flexion, ``el_x`` forearm rotation minus 90 (so 0 = neutral as in
    ``docs/conventions.md``), ``sh_x``, ``sh_y``, ``sh_z`` the humerus relative to the
    thorax frame by :func:`synergy_elbow.kinematics.shoulder_angles`; ``finger_speed`` the
    fingertip's central-difference displacement (mm per two frames) after the source's
    10 Hz 4th-order zero-phase Butterworth; ``cluster_rms_mm`` the worst rigid-fit residual
    of the three clusters used.
    """
    lm, rms = {}, []
    for name, cluster in LANDMARK_CLUSTERS.items():
        lm[name], res = reconstruct(calibrate(static, name, cluster), trial)
        rms.append(res)
    args = (lm["RGTH"], lm["RLEP"], lm["RMEP"], lm["RSPR"], lm["RSPU"])
    thorax = thorax_frame(
        points(trial, "STRN"),
        cluster_points(trial, "RSHO").mean(1),
        cluster_points(trial, "LSHO").mean(1),
    )
    rel = np.swapaxes(thorax, 1, 2) @ humerus_frame(*args[:3])
    sh = shoulder_angles(rel)
    tip = butterworth_lowpass(points(trial, "RFTP"), cutoff_hz=10.0, order=4, fs_hz=RATE_HZ)
    speed = np.linalg.norm(np.gradient(tip, axis=0), axis=1) * FINGER_SPEED_STEP_FRAMES
    return pd.DataFrame(
        {
            "el_y": elbow_flexion_deg(*args),
            "el_x": forearm_rotation_deg(*args[1:]) - 90.0,
            "sh_x": sh[:, 0],
            "sh_y": sh[:, 1],
            "sh_z": sh[:, 2],
            "finger_speed": speed,
            "cluster_rms_mm": np.max(rms, axis=0),
        }
    )


@dataclass(frozen=True)
class CropMatch:
    """Where a cropped signal sits in its full trial.

    ``offset_frames``: the full trial's frame index of the cropped file's first sample;
    ``rmse``: RMS difference there (the signal's unit); ``r``: Pearson r there; ``margin``:
    the lowest other local minimum of the RMS difference (more than ``exclude_frames``
    away) divided by ``rmse``: near 1 = a second offset fits about as well (ambiguous),
    inf = no other local minimum.
    """

    offset_frames: int
    rmse: float
    r: float
    margin: float


def crop_offset(full: FloatArray, cropped: FloatArray, *, exclude_frames: int = 5) -> CropMatch:
    """The integer offset at which ``cropped`` best matches a window of ``full`` (least RMS
    difference, no gain fitted: both in the same unit)."""
    if len(cropped) > len(full):
        raise ValueError(f"crop_offset: cropped has {len(cropped)} samples, full only {len(full)}")
    windows = sliding_window_view(full, len(cropped))
    rmse = np.sqrt(((windows - cropped) ** 2).mean(axis=1))
    best = int(np.argmin(rmse))
    padded = np.concatenate(([np.inf], rmse, [np.inf]))
    minima = np.flatnonzero((rmse < padded[:-2]) & (rmse <= padded[2:]))
    others = minima[np.abs(minima - best) > exclude_frames]
    margin = float(rmse[others].min() / rmse[best]) if others.size and rmse[best] > 0 else np.inf
    r = float(np.corrcoef(windows[best], cropped)[0, 1])
    return CropMatch(best, float(rmse[best]), r, margin)


def best_correlation_offset(full: FloatArray, cropped: FloatArray) -> int:
    """The offset maximising |Pearson r| between ``cropped`` and a window of ``full``: a
    gain-, sign- and offset-free match, for signals whose conventions differ."""
    windows = sliding_window_view(full, len(cropped))
    w = windows - windows.mean(axis=1, keepdims=True)
    c = cropped - cropped.mean()
    r = (w @ c) / (np.linalg.norm(w, axis=1) * np.linalg.norm(c) + 1e-12)
    return int(np.argmax(np.abs(r)))


def align_trial(
    static: pd.DataFrame, markers: pd.DataFrame, angles: pd.DataFrame
) -> tuple[dict[str, float], pd.DataFrame]:
    """One trial's crop match (a row of :func:`trial_tables`' crop table) and its angle
    file beside the marker-derived angles of the matched frames.

    The offset is the finger-speed match's (the same quantity on both sides); the offsets
    that best correlate elbow flexion and forearm rotation are kept as independent checks.
    """
    derived = marker_angles(static, markers)
    match = crop_offset(derived["finger_speed"].to_numpy(), angles["Finger Velocity"].to_numpy())
    independent = {
        f"{name}_offset_frames": best_correlation_offset(
            derived[angle].to_numpy(), angles[column].to_numpy()
        )
        for name, angle, column in (
            ("elbow", "el_y", "elbow flexion-extension"),
            ("forearm", "el_x", "forearm pronation-supination"),
        )
    }
    part = derived.iloc[match.offset_frames : match.offset_frames + len(angles)]
    part = part.reset_index(drop=True)
    fv = angles["Finger Velocity"].to_numpy()
    row = {
        "offset_frames": match.offset_frames,
        "speed_rmse": match.rmse,
        "speed_r": match.r,
        "margin": match.margin,
        "speed_gain": float(part["finger_speed"] @ fv / (fv @ fv)),
        **independent,
        "n_frames": len(angles),
        "n_marker_frames": len(markers),
        "cluster_rms_mm": float(part["cluster_rms_mm"].max()),
    }
    return row, pd.concat([part, angles.drop(columns=["time_s", "frame"])], axis=1)


AMBIGUOUS_R = 0.9
AMBIGUOUS_MARGIN = 1.5
"""A crop offset is flagged ambiguous when the speed match's r is below ``AMBIGUOUS_R`` or a
second local minimum comes within ``AMBIGUOUS_MARGIN`` times the best RMS difference."""


def trial_tables(folder: Path | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every shipped trial: the crop table (one row per trial, ``ambiguous`` flagged) and the
    aligned frames (database columns and marker-derived angles, with the trial keys)."""
    kw = {} if folder is None else {"folder": folder}
    angles, markers, static = load_angles(**kw), load_markers(**kw), load_static(**kw)
    rows, frames = [], []
    for key in sorted(angles):
        row, aligned = align_trial(static[key[0]], markers[key], angles[key])
        keys = dict(zip(("subject", "task", "trial"), key, strict=True))
        rows.append(keys | row)
        frames.append(aligned.assign(**keys))
    crops = pd.DataFrame(rows)
    crops["ambiguous"] = (crops["speed_r"] < AMBIGUOUS_R) | (crops["margin"] < AMBIGUOUS_MARGIN)
    return crops, pd.concat(frames, ignore_index=True)


def usable(crops: pd.DataFrame, aligned: pd.DataFrame) -> pd.DataFrame:
    """The aligned frames of the trials whose crop offset is not ambiguous."""
    keys = ["subject", "task", "trial"]
    bad = pd.MultiIndex.from_frame(crops.loc[crops["ambiguous"], keys])
    return aligned[~aligned.set_index(keys).index.isin(bad)]


def _fit(marker: FloatArray, db: FloatArray) -> dict[str, float]:
    """``db = sign * marker + offset`` (unit gain) and ``db = gain * marker + intercept``."""
    r = float(np.corrcoef(marker, db)[0, 1])
    sign = 1.0 if r >= 0 else -1.0
    offset = float(np.mean(db - sign * marker))
    gain, intercept = np.polyfit(marker, db, 1)
    return {
        "sign": sign,
        "offset_deg": offset,
        "rmse_deg": float(np.sqrt(np.mean((db - sign * marker - offset) ** 2))),
        "r": r,
        "gain": float(gain),
        "intercept_deg": float(intercept),
        "rmse_free_deg": float(np.sqrt(np.mean((db - gain * marker - intercept) ** 2))),
    }


def agreement(
    crops: pd.DataFrame, aligned: pd.DataFrame, mapping: Mapping[str, str] = MAPPING
) -> pd.DataFrame:
    """Per subject and SPEC §2 angle, the database column against the marker-derived angle
    over all the subject's trials whose crop offset is not ambiguous: the unit-gain fit
    (``sign``, ``offset_deg``, ``rmse_deg``), Pearson ``r`` and the free linear fit."""
    rows = []
    for subject, part in usable(crops, aligned).groupby("subject", sort=True):
        n_trials = part.groupby(["task", "trial"]).ngroups
        for angle, column in mapping.items():
            fit = _fit(part[angle].to_numpy(), part[column].to_numpy())
            rows.append(
                {"subject": subject, "angle": angle, "db_column": column}
                | fit
                | {"n_trials": n_trials, "n_frames": len(part)}
            )
    return pd.DataFrame(rows)


def offset_spread(table: pd.DataFrame, crops: pd.DataFrame, aligned: pd.DataFrame) -> pd.DataFrame:
    """Per angle, the cohort's sign (the majority's), the subjects whose sign differs
    (``sign_outliers``), and over the others the spread of the per-subject offsets (mean,
    SD, min, max) and the RMSE that one cohort offset leaves against each subject's own."""
    aligned = usable(crops, aligned)
    rows = []
    for angle, part in table.groupby("angle", sort=False):
        sign = float(np.sign(part["sign"].sum())) or 1.0
        outliers = part.loc[part["sign"] != sign, "subject"]
        part = part[part["sign"] == sign]
        mean = float(part["offset_deg"].mean())
        common = []
        for _, row in part.iterrows():
            frames = aligned[aligned["subject"] == row["subject"]]
            err = frames[row["db_column"]] - sign * frames[angle] - mean
            common.append(float(np.sqrt(np.mean(err**2))))
        rows.append(
            {
                "angle": angle,
                "sign": sign,
                "sign_outliers": " ".join(outliers),
                "n_subjects": len(part),
                "offset_mean_deg": mean,
                "offset_sd_deg": float(part["offset_deg"].std(ddof=1)),
                "offset_min_deg": float(part["offset_deg"].min()),
                "offset_max_deg": float(part["offset_deg"].max()),
                "rmse_own_offset_deg": float(part["rmse_deg"].mean()),
                "rmse_common_offset_deg": float(np.mean(common)),
                "r_median": float(part["r"].median()),
                "r_min": float(part["r"].abs().min()),
            }
        )
    return pd.DataFrame(rows)


DB_ANGLES = (
    "Scap_X",
    "Scap_Y",
    "Scap_Z",
    "Shoulder horiz abd-adduction",
    "Shoulder flexion-extension",
    "Shoulder internal-external rotation",
    "elbow flexion-extension",
    "forearm pronation-supination",
)
MARKER_ANGLES = ("sh_x", "sh_y", "sh_z", "el_x", "el_y")


def correlations(crops: pd.DataFrame, aligned: pd.DataFrame) -> pd.DataFrame:
    """Every database angle column against every marker-derived angle: Pearson r per
    subject (its usable trials pooled), then the median and the smallest |r| over subjects.
    Long: one row per (db_column, angle)."""
    per_subject = [
        part[[*DB_ANGLES, *MARKER_ANGLES]].corr().loc[list(DB_ANGLES), list(MARKER_ANGLES)]
        for _, part in usable(crops, aligned).groupby("subject")
    ]
    r = np.stack([p.to_numpy() for p in per_subject])
    index = pd.MultiIndex.from_product([DB_ANGLES, MARKER_ANGLES], names=["db_column", "angle"])
    return pd.DataFrame(
        {
            "r_median": np.median(r, axis=0).ravel(),
            "abs_r_min": np.abs(r).min(axis=0).ravel(),
            "n_subjects": len(per_subject),
        },
        index=index,
    ).reset_index()


def static_thorax_tilt_deg(static: pd.DataFrame) -> float:
    """Angle between :func:`thorax_frame`'s Y axis and the lab vertical in a static trial."""
    y = thorax_frame(
        points(static, "STRN"),
        cluster_points(static, "RSHO").mean(axis=1),
        cluster_points(static, "LSHO").mean(axis=1),
    )[:, :, 1]
    return float(np.degrees(np.arccos(np.clip(y[:, 2], -1.0, 1.0))).mean())


def main(argv: list[str] | None = None) -> None:
    """Write ``crops.csv``, ``agreement.csv``, ``spread.csv`` and ``correlations.csv``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/real/conventions"))
    out = parser.parse_args(argv).out
    out.mkdir(parents=True, exist_ok=True)
    crops, aligned = trial_tables()
    table = agreement(crops, aligned)
    tilt = {s: static_thorax_tilt_deg(t) for s, t in load_static().items()}
    table["thorax_tilt_deg"] = table["subject"].map(tilt)
    crops.to_csv(out / "crops.csv", index=False)
    table.to_csv(out / "agreement.csv", index=False)
    offset_spread(table, crops, aligned).to_csv(out / "spread.csv", index=False)
    correlations(crops, aligned).to_csv(out / "correlations.csv", index=False)
    print(f"wrote {out}: {len(crops)} trials, {int(crops['ambiguous'].sum())} ambiguous")


if __name__ == "__main__":
    main()
