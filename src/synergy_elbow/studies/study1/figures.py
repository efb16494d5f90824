"""Study 1 figures: RMSE of every scenario (Fig 2.8), traces (Fig 2.7), transfer (Fig 2.9)."""

from pathlib import Path

import numpy as np
import pandas as pd

from synergy_elbow.angles import ELBOW
from synergy_elbow.figures import new_figure, save_figure
from synergy_elbow.metrics import mean_rmse_rows
from synergy_elbow.studies.study1.names import input_order

COLORS = {"synergy2": "tab:blue", "synergy1": "tab:orange", "direct": "tab:green"}


def plot_rmse_bars(metrics: pd.DataFrame, path: str | Path, *, subject: str) -> Path:
    """Mean elbow RMSE (deg) of all scenarios of one subject: inputs x depth x methodology."""
    rmse = mean_rmse_rows(metrics)
    methods = list(dict.fromkeys(rmse["methodology"]))
    scenarios = (
        rmse[["inputs", "layers"]]
        .drop_duplicates()
        .sort_values(
            ["inputs", "layers"], key=lambda c: c.map(input_order) if c.name == "inputs" else c
        )
    )
    fig = new_figure(max(6.0, 0.55 * len(scenarios)), 3.6)
    ax = fig.add_subplot()
    width = 0.8 / len(methods)
    x = np.arange(len(scenarios))
    sd = metrics[(metrics["metric"] == "rmse_deg_sd") & (metrics["dof"] == "mean")]

    def per_scenario(table: pd.DataFrame, method: str) -> list[float]:
        return [
            table.loc[
                (table["methodology"] == method) & (table["inputs"] == i) & (table["layers"] == ly),
                "value",
            ].mean()
            for i, ly in scenarios.itertuples(index=False)
        ]

    for k, method in enumerate(methods):
        ax.bar(
            x + (k - (len(methods) - 1) / 2) * width,
            per_scenario(rmse, method),
            width,
            yerr=per_scenario(sd, method) if not sd.empty else None,
            capsize=2,
            error_kw={"elinewidth": 0.6},
            label=method,
            color=COLORS.get(method),
        )
    ax.set_xticks(x, [f"{i} in\nM{ly}" for i, ly in scenarios.itertuples(index=False)], fontsize=7)
    ax.set_ylabel("RMSE (deg) over el_x and el_y")
    ax.set_title(
        f"Study 1, subject {subject}: dataset-2 RMSE of every scenario (bars: SD over movements)"
    )
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def plot_traces(
    predictions: pd.DataFrame, path: str | Path, *, subject: str, n_movements: int = 4
) -> Path:
    """Measured vs predicted elbow angles of the first test movements, per methodology."""
    methods = list(dict.fromkeys(predictions["methodology"]))
    fig = new_figure(10.0, 2.2 * len(methods))
    axes = fig.subplots(len(methods), 2, squeeze=False, sharex=True)
    keep = sorted(predictions["movement"].unique())[:n_movements]
    for row, method in enumerate(methods):
        part = predictions[
            (predictions["methodology"] == method) & predictions["movement"].isin(keep)
        ]
        part = part.sort_values(["movement", "sample"])
        t = np.arange(len(part)) / 120.0
        for col, dof in enumerate(ELBOW):
            ax = axes[row, col]
            ax.plot(t, part[f"actual_{dof}"], color="k", lw=1.0, label="measured")
            ax.plot(
                t, part[f"predicted_{dof}"], color=COLORS.get(method), lw=1.0, label=f"{method}"
            )
            ax.set_ylabel(f"{dof} (deg)")
            ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time over concatenated test movements (s)")
    ids = predictions.iloc[0]
    fig.suptitle(f"Study 1, subject {subject}: M{ids['layers']} with {ids['inputs']} inputs")
    return save_figure(fig, path)


def plot_cross_subject(cross: pd.DataFrame, path: str | Path) -> Path:
    """Box plots of the cross-subject RMSE per methodology: one column per input set, one
    row per reconstruction protocol (the source's ``test`` first, then the amputee-feasible
    ones), on a shared RMSE axis so the rows compare."""
    rmse = mean_rmse_rows(cross)
    if "protocol" not in rmse.columns:
        rmse = rmse.assign(protocol="test")
    inputs = sorted(rmse["inputs"].unique(), key=input_order, reverse=True)
    protocols = list(dict.fromkeys(rmse["protocol"]))
    fig = new_figure(4.0 * len(inputs), 3.2 * len(protocols))
    axes = fig.subplots(len(protocols), len(inputs), squeeze=False, sharey=True)
    for row, protocol in zip(axes, protocols, strict=True):
        for ax, n in zip(row, inputs, strict=True):
            part = rmse[(rmse["inputs"] == n) & (rmse["protocol"] == protocol)]
            methods = list(dict.fromkeys(part["methodology"]))
            ax.boxplot(
                [part.loc[part["methodology"] == m, "value"] for m in methods],
                tick_labels=methods,
            )
            layers = part["layers"].iloc[0]
            pairs = part["test_subject"].nunique()
            ax.set_title(f"{protocol}: M{layers}, {n} inputs ({pairs}² pairs)")
            ax.set_ylabel("RMSE (deg)")
    return save_figure(fig, path)
