"""Study 3 figures: traces (Fig 4.4), P-Model boxes (4.5), accuracy of every model (4.6),
fingertip paths (4.7) and the amputee's fingertip paths (4.10)."""

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from synergy_elbow.angles import ELBOW
from synergy_elbow.figures import new_figure, save_figure, target_r_bars
from synergy_elbow.metrics import mean_rmse_rows, per_target_r
from synergy_elbow.studies.study3.names import KIND_LABELS

COLORS = {"3dof": "tab:blue", "6dof": "tab:orange"}


def _label(kind: str, inputs: str) -> str:
    return f"{KIND_LABELS.get(kind, kind)} {inputs}"


def plot_traces(
    predictions: pd.DataFrame, path: str | Path, *, subject: str, n_movements: int = 4
) -> Path:
    """Measured and P-Model elbow traces (3DOF and 6DOF) of a subject's first test movements,
    and per target the Pearson r of both P-Models on all of that subject's test movements."""
    every = predictions[(predictions["kind"] == "p") & (predictions["test_subject"] == subject)]
    movements = sorted(every["movement"].unique())[:n_movements]
    part = every[every["movement"].isin(movements)].sort_values(["movement", "sample"])
    fig = new_figure(8.0, 8.0)
    axes = fig.subplots(4, 1)
    for ax, dof in zip(axes[:2], ELBOW, strict=True):
        first = part[part["inputs"] == part["inputs"].iloc[0]]
        ax.plot(
            np.arange(len(first)), first[f"actual_{dof}"], color="0.5", lw=2.5, label="measured"
        )
        for inputs, group in part.groupby("inputs"):
            ax.plot(
                np.arange(len(group)),
                group[f"predicted_{dof}"].to_numpy(),
                color=COLORS.get(inputs),
                lw=1.2,
                label=f"P-Model {inputs}",
            )
        ax.set_ylabel(f"{dof} (deg)")
    axes[0].legend(fontsize=8, ncol=3)
    axes[1].set_xlabel(f"sample (120 Hz), test movements {movements} back to back")
    r = per_target_r(every, actual="actual_{dof}", by=("inputs",))
    for ax, dof in zip(axes[2:], ELBOW, strict=True):
        target_r_bars(ax, r[r["dof"] == dof], series="inputs", colors=COLORS)
        ax.set_ylabel(f"r per target, {dof}")
    fig.suptitle(f"Study 3, {subject}: measured and predicted elbow (Fig 4.4)")
    return save_figure(fig, path)


def plot_pmodel_boxes(metrics: pd.DataFrame, path: str | Path) -> Path:
    """Per-subject P-Model RMSE, 3DOF against 6DOF (Fig 4.5), subjects as dots."""
    rmse = mean_rmse_rows(metrics[metrics["kind"] == "p"])
    inputs = sorted(rmse["inputs"].unique())
    values = [rmse.loc[rmse["inputs"] == i, "value"].to_numpy() for i in inputs]
    fig = new_figure(4.0, 3.6)
    ax = fig.add_subplot()
    ax.boxplot(values, tick_labels=[f"P-Model {i}" for i in inputs])
    for k, v in enumerate(values, start=1):
        ax.plot(np.full(len(v), k), v, "o", color=COLORS.get(inputs[k - 1]), alpha=0.7)
    ax.set_ylabel("RMSE (deg), mean of el_x and el_y")
    ax.set_title("P-Models on their subject's test movements (Fig 4.5)", fontsize=9)
    return save_figure(fig, path)


def plot_accuracy(
    metrics: pd.DataFrame, path: str | Path, *, predictions: pd.DataFrame | None = None
) -> Path:
    """RMSE and Pearson r (mean of el_x, el_y) of every model on every subject, and with
    ``predictions`` each model's r per target over all subjects (Fig 4.6)."""
    table = metrics.copy()
    table["label"] = [_label(k, i) for k, i in zip(table["kind"], table["inputs"], strict=True)]
    labels = list(dict.fromkeys(table.sort_values(["kind", "inputs"])["label"]))
    subjects = sorted(table["test_subject"].unique())
    rows = 2 if predictions is None else 3
    fig = new_figure(max(6.0, 1.1 * len(subjects) + 2), 2.6 * rows)
    axes = fig.subplots(rows, 1)
    width = 0.8 / len(labels)
    x = np.arange(len(subjects))
    r = table[table["metric"] == "r"].groupby(["label", "test_subject"])["value"].mean()
    rmse = mean_rmse_rows(table).groupby(["label", "test_subject"])["value"].mean()
    for k, label in enumerate(labels):
        offset = x + (k - (len(labels) - 1) / 2) * width
        axes[0].bar(offset, [rmse.get((label, s), np.nan) for s in subjects], width, label=label)
        axes[1].bar(offset, [r.get((label, s), np.nan) for s in subjects], width)
    axes[0].set_ylabel("RMSE (deg)")
    axes[1].set_ylabel("Pearson r (mean of DOFs)")
    axes[0].set_xticks(x, subjects)
    axes[1].set_xticks(x, subjects)
    axes[0].legend(fontsize=7, ncol=3)
    if predictions is not None:
        r = per_target_r(predictions, actual="actual_{dof}", by=("kind", "inputs"))
        r["label"] = [_label(k, i) for k, i in zip(r["kind"], r["inputs"], strict=True)]
        target_r_bars(axes[2], r, series="label")  # mean over subjects' samples and DOFs
        axes[2].set_ylabel("r per target (mean of DOFs)")
    fig.suptitle("Study 3: every model on every subject's test movements (Fig 4.6)")
    return save_figure(fig, path)


def plot_fingertip(paths: pd.DataFrame, path: str | Path, *, subject: str) -> Path:
    """Fingertip paths in the thorax x-y plane per target: measured angles against measured
    shoulder + predicted elbow of the 6DOF-or-last input set of each model (Fig 4.7)."""
    part = paths[paths["test_subject"] == subject]
    inputs = "6dof" if "6dof" in set(part["inputs"]) else sorted(part["inputs"].unique())[-1]
    part = part[part["inputs"] == inputs]
    targets = sorted(part["target"].unique())
    cols = min(4, len(targets))
    rows = int(np.ceil(len(targets) / cols))
    fig = new_figure(3.0 * cols, 2.8 * rows)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, target in zip(axes, targets, strict=False):
        here = part[part["target"] == target]
        movement = here["movement"].min()
        here = here[here["movement"] == movement]
        measured = here[(here["source"] == "measured") & (here["model"] == here["model"].iloc[0])]
        ax.plot(measured["x_m"], measured["y_m"], color="0.4", lw=2.5, label="measured")
        for kind, group in here[here["source"] == "predicted"].groupby("kind"):
            ax.plot(group["x_m"], group["y_m"], lw=1.2, label=KIND_LABELS.get(kind, kind))
        ax.set_title(f"target {target}", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
    for ax in axes[len(targets) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7)
    fig.supxlabel("x, anterior (m)")
    fig.supylabel("y, superior (m)")
    fig.suptitle(f"Study 3, {subject}: fingertip paths, {inputs} models (Fig 4.7)")
    return save_figure(fig, path)


def plot_amputee(
    predicted: Mapping[str, Mapping[int, tuple[int, np.ndarray]]],
    healthy: Mapping[int, np.ndarray],
    targets: Mapping[int, np.ndarray],
    path: str | Path,
    *,
    subject: str,
    radius_m: float,
) -> Path:
    """The amputee's fingertip paths (measured shoulder + predicted elbow, one line per
    model) against the healthy subjects' average path per target, x-y plane (Fig 4.10)."""
    numbers = sorted(targets)
    cols = min(4, len(numbers))
    rows = int(np.ceil(len(numbers) / cols))
    fig = new_figure(3.0 * cols, 2.8 * rows)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, target in zip(axes, numbers, strict=False):
        if target in healthy:
            ax.plot(
                healthy[target][:, 0],
                healthy[target][:, 1],
                color="0.4",
                lw=2.5,
                label="healthy average",
            )
        for name, paths in predicted.items():
            mine = [tip for t, tip in paths.values() if t == target]
            if mine:
                ax.plot(mine[0][:, 0], mine[0][:, 1], lw=1.2, label=name)
        point = targets[target]
        ax.add_patch(_circle(point, radius_m))
        ax.plot(point[0], point[1], "k+")
        ax.set_title(f"target {target}", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
    for ax in axes[len(numbers) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize=6)
    fig.supxlabel("x, anterior (m)")
    fig.supylabel("y, superior (m)")
    fig.suptitle(f"Study 3, amputee {subject}: fingertip paths with predicted elbow (Fig 4.10)")
    return save_figure(fig, path)


def _circle(point: np.ndarray, radius_m: float):
    from matplotlib.patches import Circle

    return Circle((point[0], point[1]), radius_m, fill=False, ls="--", color="tab:red")
