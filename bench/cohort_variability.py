"""The cohort's reach variability against real people, with and without an overlay config.

Generates the able-bodied recordings of the synthetic cohort (all three protocols, the
default config's seed) through the pipeline's check, filter and segmentation, and puts the
sanity report's own measures (``synergy_elbow.sanity_real``: reach metrics, their
trial-to-trial CV, the 5-NN shoulder-to-elbow learner) beside those of the shipped
UE_ADLdatabase, once for the default cohort and once per ``--overlay`` file (merged into
config.yaml as ``snakemake --configfile config.yaml <overlay>`` would). It adds what the
report does not give: the time to peak speed (a fraction of the reach), and the
between-subject SD of the elbow swivel and the forearm pronation at the end of the reach.
Writes results/bench/cohort_variability.json (docs/cohort.md, "Against real people").

    python bench/cohort_variability.py --overlay config/cohort_minimum_jerk.yaml

(the default cohort beside the one before its calibration on the database). ``--real-only``
measures the database alone (its ``calibration`` entry holds the numbers the default
cohort's reach-shape values come from).
"""

import argparse
import json
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from common import (  # bench/common.py (run as python bench/cohort_variability.py)
    ROOT,
    cpu_model,
    recording_movements,
)
from scipy.signal import butter, find_peaks, sosfiltfilt

from synergy_elbow.angles import ARM_ANGLES
from synergy_elbow.cohort import generate_recording, subject_ids
from synergy_elbow.cohort.ik import swivel_of
from synergy_elbow.cohort.params import SESSIONS, CohortConfig
from synergy_elbow.io.ue_adl import RATE_HZ, load_angles, load_markers, load_static
from synergy_elbow.kinematics import arm_points
from synergy_elbow.plumbing.config import validate_config
from synergy_elbow.sanity import (
    METRICS,
    cohort_metrics,
    fingertip_speed,
    reach_window,
    segments_from_meta,
)
from synergy_elbow.sanity_real import (
    COHORT_ELBOW,
    COHORT_SHOULDER,
    REAL_ELBOW,
    REAL_SHOULDER,
    REAL_TASKS,
    cohort_frames,
    learner_scores,
    real_frames,
    real_reach_metrics,
    spread,
)
from synergy_elbow.studies.real.conventions import (
    LANDMARK_CLUSTERS,
    calibrate,
    forearm_rotation_deg,
    points,
    reconstruct,
)

OUT = Path("results/bench/cohort_variability.json")
THRESHOLD = 0.10  # the sanity report's reach window


def merged(base: dict, overlay: dict) -> dict:
    """``overlay`` merged into ``base`` key by key (as Snakemake merges config files)."""
    out = dict(base)
    for k, v in overlay.items():
        out[k] = merged(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def cohort_movements(cfg: dict) -> tuple[list[pd.DataFrame], dict]:
    """Every able-bodied recording's movements (with protocol, subject, session) and metas."""
    cohort = CohortConfig.model_validate(cfg["data"]["synthetic"])
    pre = cfg["preprocess"]
    tables, metas = [], {}
    for protocol in cfg["data"]["protocols"]:
        for subject in subject_ids(cohort, protocol):
            if subject.startswith("A"):
                continue
            for session in SESSIONS[protocol]:
                rec = generate_recording(protocol, subject, session, cfg=cohort, seed=cfg["seed"])
                mv = recording_movements(rec, subject, pre)
                for i, (key, value) in enumerate(
                    {"protocol": protocol, "subject": subject, "session": session}.items()
                ):
                    mv.insert(i, key, value)
                tables.append(mv)
                metas[protocol, subject, session] = rec.meta
    return tables, metas


def cohort_reach_ends(tables: list[pd.DataFrame], metas: dict, fs_hz: float) -> pd.DataFrame:
    """Per movement: time to peak speed / reach duration, and the elbow swivel (thorax
    frame) and pronation ``el_x`` at the reach's end (the 10 %-of-peak crossing), deg."""
    rows = []
    for mv in tables:
        key = tuple(mv[["protocol", "subject", "session"]].iloc[0])
        meta = {**metas[key], "fs_hz": fs_hz}
        samples = mv.assign(time_s=mv["onset_s"] + mv["time_s"]).reset_index(drop=True)
        seg = segments_from_meta(meta)
        for idx in samples.groupby("movement").indices.values():
            pos, speed = fingertip_speed(samples.iloc[idx], meta, cutoff_hz=None)
            i0, i1 = 0, len(idx)
            start, peak, end = reach_window(speed, pos, i0, i1, threshold=THRESHOLD)
            angles = {c: samples[c].to_numpy()[idx[end]] for c in ARM_ANGLES}
            pts = arm_points({c: np.array([v]) for c, v in angles.items()}, seg)
            swivel = swivel_of(pts["fingertip"], pts["elbow"], seg)[0]
            rows.append(
                {
                    "protocol": key[0],
                    "subject": key[1],
                    "session": key[2],
                    "target": int(samples["target"].iloc[idx[0]]),
                    "t_peak": (peak - start) / max(end - start, 1),
                    "swivel_deg": float(swivel),
                    "el_x_deg": float(angles["el_x"]),
                }
            )
    return pd.DataFrame(rows)


def _swivel_lab(shoulder, elbow, tip) -> np.ndarray:
    """Swivel (deg) as ``cohort.ik.swivel_of`` defines it, about the lab's vertical (Z up)."""
    axis = tip - shoulder
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    down = np.array([0.0, 0.0, -1.0])
    e0 = down - (axis @ down)[:, None] * axis
    e0 = e0 / np.linalg.norm(e0, axis=-1, keepdims=True)
    e1 = np.cross(e0, axis)
    radial = elbow - shoulder
    radial = radial - (radial * axis).sum(-1, keepdims=True) * axis
    return np.degrees(np.arctan2((radial * e1).sum(-1), (radial * e0).sum(-1)))


def real_reach_ends(markers: dict, statics: dict) -> pd.DataFrame:
    """Per forward/across trial: time to peak, swivel (greater tubercle, epicondyle
    midpoint, fingertip; lab vertical) and marker pronation (``el_x``) at the reach end."""
    rows = []
    sos = butter(4, 6.0, fs=RATE_HZ, output="sos")
    for (subject, task, trial), df in sorted(markers.items()):
        if task not in REAL_TASKS:
            continue
        lm = {
            n: reconstruct(calibrate(statics[subject], n, c), df)[0]
            for n, c in LANDMARK_CLUSTERS.items()
        }
        tip = points(df, "RFTP")
        pos = sosfiltfilt(sos, tip / 1000.0, axis=0)
        speed = np.linalg.norm(np.gradient(pos, 1.0 / RATE_HZ, axis=0), axis=1)
        start, peak, end = reach_window(speed, pos, 0, len(pos), threshold=THRESHOLD)
        elbow = (lm["RLEP"] + lm["RMEP"]) / 2
        swivel = _swivel_lab(lm["RGTH"][end : end + 1], elbow[end : end + 1], tip[end : end + 1])
        pron = forearm_rotation_deg(
            *(lm[n][end : end + 1] for n in ("RLEP", "RMEP", "RSPR", "RSPU"))
        )
        rows.append(
            {
                "subject": subject,
                "task": task,
                "trial": int(trial),
                "t_peak": (peak - start) / max(end - start, 1),
                "swivel_deg": float(swivel[0]),
                "el_x_deg": float(pron[0] - 90.0),
            }
        )
    return pd.DataFrame(rows)


def real_path_shape(markers: dict) -> pd.DataFrame:
    """Per forward/across trial: the fingertip's largest sideways deviation (signed) and its
    largest rise above the chord (both / distance, in the reach window) and the number of
    speed peaks of 5 % prominence in it; lab Z is up, the table the reaches start and end on."""
    rows = []
    sos = butter(4, 6.0, fs=RATE_HZ, output="sos")
    for (subject, task, _trial), df in sorted(markers.items()):
        if task not in REAL_TASKS:
            continue
        pos = sosfiltfilt(sos, points(df, "RFTP") / 1000.0, axis=0)
        speed = np.linalg.norm(np.gradient(pos, 1.0 / RATE_HZ, axis=0), axis=1)
        start, _, end = reach_window(speed, pos, 0, len(pos), threshold=THRESHOLD)
        chord = pos[end] - pos[start]
        dist = float(np.linalg.norm(chord))
        unit = chord / dist
        side = np.cross(unit, [0.0, 0.0, 1.0])
        side /= np.linalg.norm(side)
        rel = pos[start : end + 1] - pos[start]
        lateral = rel @ side / dist
        window = speed[start : end + 1]
        peaks, _ = find_peaks(window / window.max(), prominence=0.05)
        rows.append(
            {
                "subject": subject,
                "task": task,
                "lateral": float(lateral[np.argmax(np.abs(lateral))]),
                "lift": float((rel @ np.cross(side, unit)).max() / dist),
                "peaks": len(peaks),
            }
        )
    return pd.DataFrame(rows)


def real_calibration(real: pd.DataFrame, ends: pd.DataFrame, shape: pd.DataFrame) -> dict:
    """Per task the numbers the cohort's reach-shape values come from (docs/cohort.md)."""
    out = {}
    for t, name in REAL_TASKS.items():
        m = real[real["task"] == t].groupby("subject")
        e = ends[ends["task"] == t].groupby("subject")
        part = shape[shape["task"] == t]
        g = part.groupby("subject")
        out[name] = {
            "distance_m_median": float(real.loc[real["task"] == t, "distance_m"].median()),
            "duration_between_sd_over_mean": float(
                m["duration_s"].mean().std() / m["duration_s"].mean().mean()
            ),
            "t_peak_between_sd": float(e["t_peak"].mean().std()),
            "lateral_between_sd": float(g["lateral"].mean().std()),
            "lateral_trial_sd": float(g["lateral"].std().median()),
            "lift_median": float(part["lift"].median()),
            "lift_between_sd": float(g["lift"].mean().std()),
            "lift_trial_cv": float((g["lift"].std() / g["lift"].mean()).median()),
            "trials_with_two_speed_peaks": int((part["peaks"] >= 2).sum()),
            "trials": len(part),
        }
    return out


def between_sd(ends: pd.DataFrame, movement: list[str], column: str) -> float:
    """Median over movements of the SD across subjects of each subject's median value."""
    per = ends.groupby([*movement, "subject"])[column].median()
    sd = per.groupby(level=list(range(len(movement)))).std()
    return float(sd.median())


def _summary(metrics: pd.DataFrame, name: str) -> dict:
    out = {}
    for m in METRICS:
        v = metrics[m].dropna().to_numpy(float)
        out[m] = {
            "median": float(np.median(v)),
            "p5": float(np.percentile(v, 5)),
            "p95": float(np.percentile(v, 95)),
        }
    return {name: out}


def learners_mean(table: pd.DataFrame) -> dict:
    by = table.groupby("split")[["rmse_deg", "r2"]].mean()
    return {s: {k: float(v) for k, v in by.loc[s].items()} for s in by.index} | {
        "subjects": int(table["subject"].nunique())
    }


def measure_cohort(cfg: dict) -> dict:
    tables, metas = cohort_movements(cfg)
    fs = float(cfg["preprocess"]["fs_hz"])
    metrics, _, _ = cohort_metrics(tables, metas, fs_hz=fs)
    ends = cohort_reach_ends(tables, metas, fs)
    result = {
        "reaches": len(metrics),
        "metrics": _summary(metrics, "cohort")["cohort"],
        "cv": spread(metrics, ["protocol", "subject", "session", "target"]),
        "by_protocol": {
            p: {
                "metrics": _summary(part, "cohort")["cohort"],
                "cv": spread(part, ["protocol", "subject", "session", "target"]),
            }
            for p, part in metrics.groupby("protocol")
        },
        "t_peak": {
            "median": float(ends["t_peak"].median()),
            "p5": float(ends["t_peak"].quantile(0.05)),
            "p95": float(ends["t_peak"].quantile(0.95)),
            "within_sd": float(
                ends.groupby(["protocol", "subject", "session", "target"])["t_peak"].std().median()
            ),
        },
        "between_sd_deg": {},
        "learner": {},
    }
    for p, part in ends.groupby("protocol"):
        result["between_sd_deg"][p] = {
            c: between_sd(part, ["session", "target"], c) for c in ("swivel_deg", "el_x_deg")
        }
        result["by_protocol"][p]["t_peak_median"] = float(part["t_peak"].median())
    for p in sorted({t["protocol"].iloc[0] for t in tables}):
        frames = cohort_frames([t for t in tables if t["protocol"].iloc[0] == p])
        scores = learner_scores(frames, x=COHORT_SHOULDER, y=COHORT_ELBOW)
        result["learner"][p] = learners_mean(scores)
    return result, metrics


def measure_real() -> dict:
    markers = load_markers()
    real = real_reach_metrics(markers)
    ends = real_reach_ends(markers, load_static())
    out = {"reaches": len(real), "metrics": {}, "cv": {}, "t_peak": {}, "between_sd_deg": {}}
    for t, name in REAL_TASKS.items():
        part = real[real["task"] == t]
        out["metrics"] |= _summary(part, name)
        out["cv"][name] = spread(part, ["subject"])
        e = ends[ends["task"] == t]
        out["t_peak"][name] = {
            "median": float(e["t_peak"].median()),
            "p5": float(e["t_peak"].quantile(0.05)),
            "p95": float(e["t_peak"].quantile(0.95)),
            "within_sd": float(e.groupby("subject")["t_peak"].std().median()),
        }
        out["between_sd_deg"][name] = {
            c: between_sd(e, ["task"], c) for c in ("swivel_deg", "el_x_deg")
        }
    out["calibration"] = real_calibration(real, ends, real_path_shape(markers))
    scores = learner_scores(real_frames(load_angles()), x=REAL_SHOULDER, y=REAL_ELBOW)
    out["learner"] = learners_mean(scores)
    return out, real


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--overlay", action="append", default=[], help="overlay config file")
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--real-only", action="store_true", help="the database only")
    args = parser.parse_args(argv)
    base = yaml.safe_load((ROOT / "config.yaml").read_text())
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
    ).stdout.strip()
    result = {"date": time.strftime("%Y-%m-%d"), "cpu": cpu_model(), "commit": commit, "cases": {}}
    start = time.perf_counter()
    result["real"], _ = measure_real()
    print("real", json.dumps(result["real"]), flush=True)
    cases = {} if args.real_only else {"default": {}}
    cases |= {str(p): yaml.safe_load(Path(p).read_text()) for p in args.overlay}
    for name, overlay in cases.items():
        cfg = validate_config(merged(base, overlay))
        result["cases"][name], _ = measure_cohort(cfg)
        print(name, json.dumps(result["cases"][name]), flush=True)
    result["wall_s"] = round(time.perf_counter() - start, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
