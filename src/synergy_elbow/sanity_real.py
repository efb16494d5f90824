"""The cohort against real people (issue 27 item 5): the same reach metrics and one fixed
learner on the synthetic cohort and on the shipped UE_ADLdatabase (docs/real_people.md).

* **Reach metrics** (``sanity.METRICS``, ``sanity.reach_window``'s outward reach at 10 % of
  peak speed): on the database's fingertip marker ``RFTP`` (mm → m, low-passed at 6 Hz as
  the cohort's fingertip is), one reach per forward (``F``) or across (``A``) trial.
* **Trial-to-trial spread**: the coefficient of variation (SD / mean) of each metric over
  one person's repetitions of one movement (a cohort subject's target, a real subject's
  task), its median over them.
* **How well the shoulder fixes the elbow**: one fixed learner, 5 nearest neighbours on the
  standardised shoulder angles predicting elbow flexion, within a subject (earlier
  repetitions → later ones) and across subjects (leave one subject out), RMSE and R² per
  test subject, their mean. The database's shoulder angles are in its own convention
  (docs/real_people.md); the learner needs no more than that.
"""

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy.signal import butter, sosfiltfilt

from synergy_elbow.io.ue_adl import SPEC_MAPPING
from synergy_elbow.sanity import METRICS, _reach_metrics, reach_window

REAL_TASKS = {"F": "forward", "A": "across"}
"""The database's reaching tasks, as the report names them."""
REAL_SHOULDER = tuple(SPEC_MAPPING[c] for c in ("sh_x", "sh_y", "sh_z"))
REAL_ELBOW = SPEC_MAPPING["el_y"]
"""SPEC §2's el_y (the same sign, an offset per subject: docs/real_people.md)."""
COHORT_SHOULDER = ("sh_x", "sh_y", "sh_z")
COHORT_ELBOW = "el_y"
NEIGHBOURS = 5
WITHIN_SHARE = 0.6
"""Within a subject the first 60 % of the repetitions train (real: trials 1-3 of 5)."""
STRIDE = 4
"""Every 4th frame feeds the learner (neighbouring frames at 100-120 Hz nearly repeat)."""


def real_reach_metrics(
    markers: Mapping[tuple[str, str, int], pd.DataFrame],
    /,
    *,
    cutoff_hz: float = 6.0,
    threshold: float = 0.10,
) -> pd.DataFrame:
    """One row per forward or across trial: the outward reach's metrics of ``RFTP``."""
    rows = []
    for (subject, task, trial), df in sorted(markers.items()):
        if task not in REAL_TASKS:
            continue
        fs = 1.0 / float(np.median(np.diff(df["time_s"].to_numpy(float))))
        pos = df[["RFTP_X", "RFTP_Y", "RFTP_Z"]].to_numpy(float) / 1000.0
        pos = sosfiltfilt(butter(4, cutoff_hz, fs=fs, output="sos"), pos, axis=0)
        speed = np.linalg.norm(np.gradient(pos, 1.0 / fs, axis=0), axis=1)
        start, peak, end = reach_window(speed, pos, 0, len(pos), threshold=threshold)
        metrics = _reach_metrics(pos, speed, start, peak, end, fs)
        rows.append({"subject": subject, "task": task, "trial": int(trial), **metrics})
    return pd.DataFrame(rows)


def spread(metrics: pd.DataFrame, by: Sequence[str]) -> dict[str, float]:
    """Per metric the median over ``by`` groups of the coefficient of variation over the
    group's repetitions (groups of at least 3)."""
    out = {}
    for m in METRICS:
        g = metrics.groupby(list(by))[m]
        cv = (g.std() / g.mean())[g.size() >= 3]
        out[m] = float(cv.median()) if len(cv) else float("nan")
    return out


def _fit_score(train: pd.DataFrame, test: pd.DataFrame, x: Sequence[str], y: str) -> dict:
    from sklearn.neighbors import KNeighborsRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    model = make_pipeline(StandardScaler(), KNeighborsRegressor(n_neighbors=NEIGHBOURS))
    model.fit(train[list(x)].to_numpy(float), train[y].to_numpy(float))
    truth = test[y].to_numpy(float)
    error = model.predict(test[list(x)].to_numpy(float)) - truth
    rmse = float(np.sqrt(np.mean(error**2)))
    return {"rmse_deg": rmse, "r2": float(1 - np.mean(error**2) / np.var(truth))}


def learner_scores(
    frames: pd.DataFrame, /, *, x: Sequence[str], y: str, rank: str = "rank"
) -> pd.DataFrame:
    """Within and across subjects, one row per (``split``, test subject): the fixed learner's
    RMSE (deg) and R². ``frames``: ``subject``, ``rank`` (a repetition's order within its
    subject and movement, 1 = first; the within split trains on the first
    ``WITHIN_SHARE`` of them), ``x`` and ``y``."""
    rows = []
    for subject, own in frames.groupby("subject", sort=True):
        last = own.groupby("group")[rank].transform("max")
        early = own[rank] <= np.maximum(1, np.floor(WITHIN_SHARE * last))
        if early.any() and (~early).any():
            rows.append(
                {"split": "within", "subject": subject, **_fit_score(own[early], own[~early], x, y)}
            )
        others = frames[frames["subject"] != subject]
        if len(others):
            rows.append({"split": "across", "subject": subject, **_fit_score(others, own, x, y)})
    return pd.DataFrame(rows)


def real_frames(angles: Mapping[tuple[str, str, int], pd.DataFrame], /) -> pd.DataFrame:
    """The database's reaching trials as the learner's frames (every ``STRIDE``-th)."""
    parts = []
    for (subject, task, trial), df in sorted(angles.items()):
        if task not in REAL_TASKS:
            continue
        part = df[[*REAL_SHOULDER, REAL_ELBOW]].iloc[::STRIDE]
        parts.append(part.assign(subject=subject, group=task, rank=int(trial)))
    return pd.concat(parts, ignore_index=True)


def cohort_frames(movements: Sequence[pd.DataFrame], /) -> pd.DataFrame:
    """Cohort movements (one protocol) as the learner's frames (every ``STRIDE``-th)."""
    parts = []
    for table in movements:
        if not {*COHORT_SHOULDER, COHORT_ELBOW} <= set(table.columns):
            continue
        part = table.iloc[::STRIDE]
        rank = part.groupby(["session", "target"])["repetition"].rank(method="dense")
        group = part["session"].astype(str) + "/" + part["target"].astype(str)
        parts.append(
            part[["subject", *COHORT_SHOULDER, COHORT_ELBOW]].assign(group=group, rank=rank)
        )
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def comparison_table(cohort: pd.DataFrame, real: pd.DataFrame) -> pd.DataFrame:
    """Per metric: the cohort's median (p5-p95) beside the real forward and across reaches',
    and whether the cohort's median lies inside each real p5-p95."""
    rows = []
    for m in METRICS:
        row = {"metric": m}
        for name, values in [("cohort", cohort[m])] + [
            (REAL_TASKS[t], real.loc[real["task"] == t, m]) for t in REAL_TASKS
        ]:
            v = values.dropna().to_numpy(float)
            row |= {
                f"{name}_median": float(np.median(v)),
                f"{name}_p5": float(np.percentile(v, 5)),
                f"{name}_p95": float(np.percentile(v, 95)),
            }
        for t in REAL_TASKS.values():
            row[f"inside_{t}"] = bool(row[f"{t}_p5"] <= row["cohort_median"] <= row[f"{t}_p95"])
        rows.append(row)
    return pd.DataFrame(rows)


def report_section(
    comparison: pd.DataFrame,
    spreads: Mapping[str, Mapping[str, float]],
    learners: Mapping[str, pd.DataFrame],
) -> str:
    """The sanity report's section on real people."""

    def cell(row, name: str, digits: int = 2) -> str:
        f = f"{{:.{digits}f}}"
        lo, hi = f.format(row[f"{name}_p5"]), f.format(row[f"{name}_p95"])
        return f"{f.format(row[f'{name}_median'])} ({lo}-{hi})"

    lines = [
        "## Against real people (UE_ADLdatabase)",
        "",
        "The same reach metrics on the shipped database's fingertip marker (16 adults, 5 "
        "forward and 5 across reaches each, low-passed at 6 Hz; docs/real_people.md), median "
        "(p5-p95). Its tasks are not the cohort's: compare spreads as well as medians.",
        "",
        "| metric | cohort | real forward | real across | cohort median inside real p5-p95 |",
        "| --- | --- | --- | --- | --- |",
    ]
    for row in comparison.to_dict("records"):
        digits = 3 if row["metric"] == "max_deviation_ratio" else 2
        inside = " / ".join("yes" if row[f"inside_{t}"] else "**no**" for t in REAL_TASKS.values())
        lines.append(
            f"| {row['metric']} | {cell(row, 'cohort', digits)} | {cell(row, 'forward', digits)} "
            f"| {cell(row, 'across', digits)} | {inside} |"
        )
    lines += [
        "",
        "Trial-to-trial spread: the median coefficient of variation over one person's "
        "repetitions of one movement (a cohort target, a real task).",
        "",
        "| metric | " + " | ".join(spreads) + " |",
        "| --- | " + " | ".join("---" for _ in spreads) + " |",
    ]
    for m in METRICS:
        lines.append(f"| {m} | " + " | ".join(f"{s[m]:.3f}" for s in spreads.values()) + " |")
    lines += [
        "",
        f"How well the shoulder fixes the elbow: {NEIGHBOURS} nearest neighbours on the "
        "standardised shoulder angles predicting elbow flexion; within a subject (the first "
        f"{WITHIN_SHARE:.0%} of the repetitions → the rest), across subjects (leave one "
        "out); mean over test subjects.",
        "",
        "| data | subjects | within RMSE | within R² | across RMSE | across R² |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, table in learners.items():
        by = table.groupby("split")[["rmse_deg", "r2"]].mean()
        w, a = by.reindex(["within", "across"]).to_dict("index").values()
        lines.append(
            f"| {name} | {table['subject'].nunique()} | {w['rmse_deg']:.1f}° | {w['r2']:.2f} "
            f"| {a['rmse_deg']:.1f}° | {a['r2']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def real_people_section(
    folder, cohort_metrics: pd.DataFrame, movements: Sequence[pd.DataFrame]
) -> tuple[str, pd.DataFrame]:
    """The section and its comparison table, from the database in ``folder`` and the
    cohort's reach metrics and movements (every protocol's; the learner per protocol)."""
    from synergy_elbow.io.ue_adl import load_angles, load_markers

    real = real_reach_metrics(load_markers(folder))
    comparison = comparison_table(cohort_metrics, real)
    spreads = {
        "cohort": spread(cohort_metrics, ["protocol", "subject", "session", "target"]),
        **{
            f"real {name}": spread(real[real["task"] == t], ["subject"])
            for t, name in REAL_TASKS.items()
        },
    }
    learners = {}
    protocols = sorted({str(m["protocol"].iloc[0]) for m in movements if len(m)})
    for p in protocols:
        frames = cohort_frames([m for m in movements if len(m) and m["protocol"].iloc[0] == p])
        if len(frames) and frames["subject"].nunique() > 1:
            learners[f"cohort {p}"] = learner_scores(frames, x=COHORT_SHOULDER, y=COHORT_ELBOW)
    learners["real reaches"] = learner_scores(
        real_frames(load_angles(folder)), x=REAL_SHOULDER, y=REAL_ELBOW
    )
    return report_section(comparison, spreads, learners), comparison
