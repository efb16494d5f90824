"""Study 2 tables, group comparisons and the summary beside the source (SPEC §7)."""

from collections.abc import Mapping

import numpy as np
import pandas as pd

from synergy_elbow.metrics import mean_rmse_rows
from synergy_elbow.stats import Result, compare_groups, format_anova_markdown
from synergy_elbow.tables import to_markdown

# SPEC §7: the source's results, for the side-by-side summary (shape, not exact values).
SOURCE = {
    "rmse_drl_deg": 5.14,
    "rmse_human_avg_deg": 4.03,
    "reach_drl_cm": 3.03,
    "reach_human_avg_cm": 1.75,
    "rmse_sparse_deg": 6.35,
    "rmse_hybrid_deg": 5.72,
    "improvement_pct": (1.2, 18.5),
}
COMPARISONS = {"scenario_a": ("DRL", "HumanAvg"), "scenario_b": ("Sparse", "Hybrid")}


def scenario_a_table(metrics: pd.DataFrame) -> pd.DataFrame:
    """Per held-out subject and model kind: RMSE per DOF and mean (deg), r per DOF."""
    part = metrics[metrics["scenario"] == "A"].copy()
    part["column"] = part["metric"] + "_" + part["dof"]
    wide = part.pivot_table(
        index=["test_subject", "kind"], columns="column", values="value", aggfunc="first"
    )
    wide.columns.name = None
    return wide.reset_index().sort_values(["kind", "test_subject"], ignore_index=True)


def reach_table(reach: pd.DataFrame) -> pd.DataFrame:
    """Scenario A target-reaching error per model kind and target (0 = all targets), cm."""
    part = reach[reach["scenario"] == "A"].assign(cm=lambda d: d["reach_error_m"] * 100)
    per_target = part.groupby(["kind", "target"])["cm"].agg(["mean", "std", "count"])
    overall = part.groupby("kind")["cm"].agg(["mean", "std", "count"])
    overall.index = pd.MultiIndex.from_tuples([(k, 0) for k in overall.index])
    out = pd.concat([per_target, overall]).rename_axis(["kind", "target"]).reset_index()
    out = out.rename(columns={"mean": "reach_error_cm", "std": "sd_cm", "count": "movements"})
    return out.sort_values(["kind", "target"], ignore_index=True)


def table_3_1(metrics: pd.DataFrame) -> pd.DataFrame:
    """Table 3.1: per model subject, mean cross-subject RMSE of Sparse and Hybrid, % better."""
    part = mean_rmse_rows(metrics[metrics["scenario"] == "B"])
    wide = part.pivot_table(index="model_subject", columns="kind", values="value", aggfunc="mean")
    wide = wide.reindex(columns=["Sparse", "Hybrid"])
    wide["improvement_pct"] = 100 * (wide["Sparse"] - wide["Hybrid"]) / wide["Sparse"]
    wide.columns.name = None
    wide = wide.rename(columns={"Sparse": "sparse_rmse_deg", "Hybrid": "hybrid_rmse_deg"})
    return wide.reset_index()


def comparisons(metrics: pd.DataFrame, *, alpha: float) -> dict[str, Result | str]:
    """One-way ANOVA (then Tukey) of the mean RMSE: DRL vs Human-Avg over the held-out
    subjects, Sparse vs Hybrid over every (model, test subject) pair. Too few observations
    give the reason as a string instead of a result."""
    out: dict[str, Result | str] = {}
    rmse = mean_rmse_rows(metrics)
    for name, kinds in COMPARISONS.items():
        # compare_groups orders the groups by first appearance: the baseline first
        part = pd.concat([rmse[rmse["kind"] == kind] for kind in kinds])
        try:
            out[name] = compare_groups(part, group="kind", value="value", alpha=alpha)
        except ValueError as err:
            out[name] = f"not computed: {err}"
    return out


def anova_table(results: Mapping[str, Result | str]) -> pd.DataFrame:
    """All comparison tables stacked (``table`` names the comparison and the block)."""
    frames = []
    for name, result in results.items():
        if isinstance(result, str):
            frames.append(pd.DataFrame({"table": [f"{name}.note"], "note": [result]}))
            continue
        for block, frame in result.items():
            shown = frame.reset_index() if block == "anova" else frame
            frames.append(shown.assign(table=f"{name}.{block}"))
    out = pd.concat(frames, ignore_index=True)
    return out[["table", *[c for c in out.columns if c != "table"]]]


def study2_tables(
    metrics: pd.DataFrame,
    reach: pd.DataFrame,
    similarity: pd.DataFrame,
    results: Mapping[str, Result | str],
) -> dict[str, pd.DataFrame]:
    """The study's tables by name (``names.TABLE_SCHEMAS``): Scenario A, reach, Table 3.1,
    the ANOVAs and the similarity of the training data. Each has a ``table`` column: the
    table's name, or for the ANOVAs the comparison and block of each row."""
    tables = {
        "scenario_a": scenario_a_table(metrics),
        "reach": reach_table(reach),
        "table_3_1": table_3_1(metrics),
        "anova": anova_table(results),
        "similarity": similarity,
    }
    return {
        name: table if "table" in table.columns else table.assign(table=name)
        for name, table in tables.items()
    }


def tables_markdown(tables: Mapping[str, pd.DataFrame]) -> str:
    """The tables page: every table but the similarity (a figure shows it); a ``table``
    column that only repeats the table's name is left out."""

    def shown(name: str, table: pd.DataFrame) -> pd.DataFrame:
        return table.drop(columns="table") if (table["table"] == name).all() else table

    parts = [
        f"## {name}\n\n{to_markdown(shown(name, t))}\n"
        for name, t in tables.items()
        if name != "similarity"
    ]
    return "# Study 2 tables\n\n" + "\n".join(parts)


def _mean(table: pd.DataFrame, kind: str, column: str) -> float:
    values = table.loc[table["kind"] == kind, column]
    return float(values.mean()) if len(values) else float("nan")


def summary_markdown(
    metrics: pd.DataFrame,
    reach: pd.DataFrame,
    similarity: pd.DataFrame,
    tracking: pd.DataFrame,
    results: Mapping[str, Result | str],
    *,
    synthetic: bool,
    max_mean_error_m: float,
) -> str:
    """The study-2 summary: our numbers beside the source's (SPEC §7)."""
    a = scenario_a_table(metrics)
    r = reach_table(reach)
    r_all = r[r["target"] == 0]
    t31 = table_3_1(metrics)
    rmse_b = mean_rmse_rows(metrics[metrics["scenario"] == "B"])
    sim = similarity.groupby("subject")["r"].mean()
    humans = sim.drop("DRL", errors="ignore")
    frames = {"a": (a, "rmse_deg_mean"), "reach": (r_all, "reach_error_cm"), "b": (rmse_b, "value")}
    rows = [
        (label, _mean(frames[where][0], kind, frames[where][1]), SOURCE[key])
        for label, where, kind, key in (
            ("Scenario A RMSE, DRL-Model (deg)", "a", "DRL", "rmse_drl_deg"),
            ("Scenario A RMSE, Human-Avg-Model (deg)", "a", "HumanAvg", "rmse_human_avg_deg"),
            ("Target-reaching error, DRL (cm)", "reach", "DRL", "reach_drl_cm"),
            ("Target-reaching error, Human-Avg (cm)", "reach", "HumanAvg", "reach_human_avg_cm"),
            ("Scenario B RMSE, Human-Sparse (deg)", "b", "Sparse", "rmse_sparse_deg"),
            ("Scenario B RMSE, Hybrid (deg)", "b", "Hybrid", "rmse_hybrid_deg"),
        )
    ]
    table = pd.DataFrame(rows, columns=["quantity", "ours", "source"])
    lo, hi = SOURCE["improvement_pct"]
    better = int((t31["improvement_pct"] > 0).sum())
    lines = [
        "# Study 2 summary: DRL motion cloning and data augmentation (SPEC §7)",
        "",
        (
            "**Synthetic data.** These numbers come from the embedded synthetic cohort and our "
            "own MuJoCo arm, not from the source's recordings or its Unity arm: compare the "
            "shape (which model wins, by how much), not the values."
            if synthetic
            else "Data: the recordings of `data.folder`."
        ),
        "",
        to_markdown(table, floatfmt=".2f"),
        "",
        "DRL policy: mean fingertip-to-point error per target "
        f"{tracking['mean_error_m'].min() * 100:.2f}-"
        f"{tracking['mean_error_m'].max() * 100:.2f} cm, "
        f"max {tracking['max_error_m'].max() * 100:.2f} cm (limit {max_mean_error_m * 100:.1f} cm "
        "mean per target).",
        "",
        f"Similarity to the all-subject average (mean Pearson r over targets and DOFs): DRL "
        f"{sim.get('DRL', np.nan):.3f}; human subjects {humans.min():.3f}-{humans.max():.3f} "
        f"(mean {humans.mean():.3f}).",
        "",
        f"Table 3.1: Hybrid better than Human-Sparse for {better} of {len(t31)} model subjects; "
        f"improvement {t31['improvement_pct'].min():.1f} % to {t31['improvement_pct'].max():.1f} % "
        f"(source: {lo} % to {hi} %, Hybrid better for every model).",
        "",
        to_markdown(t31, floatfmt=".2f"),
        "",
    ]
    for name, result in results.items():
        title = {
            "scenario_a": "Scenario A: DRL vs Human-Avg",
            "scenario_b": "Scenario B: Sparse vs Hybrid",
        }[name]
        lines += (
            [f"## {title}", "", result, ""]
            if isinstance(result, str)
            else [format_anova_markdown(result, title=title)]
        )
    return "\n".join(lines) + "\n"
