"""The real-people study's tables and summary: study 1's statistics (ANOVA, Tukey HSD) and
numbered tables per cohort, task set and input set, the overview of every evaluation, and
the summary that puts the database's numbers beside the synthetic cohort's."""

from collections.abc import Mapping

import pandas as pd

from synergy_elbow.metrics import mean_rmse_rows
from synergy_elbow.stats import compare_groups, format_anova_markdown
from synergy_elbow.studies.real.names import DATABASE, prefix
from synergy_elbow.studies.real.slices import SummariseRealSlice
from synergy_elbow.studies.study1.stats import (
    comparisons,
    correlation_table,
    numbered_tables,
    tables_markdown,
)

Result = Mapping[str, pd.DataFrame]


def loso_rows(generic: pd.DataFrame, *, tasks: str, inputs: str) -> pd.DataFrame:
    """Each left-out subject's RMSE per generic methodology."""
    rmse = mean_rmse_rows(generic)
    rmse = rmse[(rmse["tasks"] == tasks) & (rmse["inputs"] == inputs)]
    return rmse[["cohort", "tasks", "inputs", "methodology", "subject", "value"]].rename(
        columns={"value": "rmse_deg"}
    )


def comparison_sets(
    metrics: pd.DataFrame,
    cross: pd.DataFrame,
    generic: pd.DataFrame,
    *,
    tasks: str,
    inputs: str,
    cfg: SummariseRealSlice,
) -> dict[str, Result]:
    """Study 1's comparisons of one task and input set (personalised = within-subject, the
    cross-subject ones per calibration) and, with two or more generic methodologies, the
    leave-one-subject-out generic models' (``loso_<inputs>``)."""
    m, c = metrics[metrics["tasks"] == tasks], cross[cross["tasks"] == tasks]
    sets = comparisons(
        m,
        c,
        layers=cfg.layers,
        inputs=inputs,
        cross_inputs=[inputs],
        alpha=cfg.alpha,
        protocols=cfg.calibrations,
    )
    loso = loso_rows(generic, tasks=tasks, inputs=inputs)
    if loso["methodology"].nunique() > 1:
        sets[f"loso_{inputs}"] = compare_groups(
            loso, group="methodology", value="rmse_deg", alpha=cfg.alpha
        )
    return sets


def _overview_rows(sets: Mapping[str, Result], loso: pd.DataFrame, ids: dict) -> list[dict]:
    rows = []
    for key, result in sets.items():
        if key.startswith("loso"):
            continue
        kind, _, *calibration = key.split("_")
        evaluation = "within" if kind == "personalised" else f"cross_{(calibration or ['test'])[0]}"
        for g in result["descriptives"].itertuples():
            rows.append(ids | {"evaluation": evaluation, "methodology": g.group, "n": g.count})
            rows[-1] |= {"mean_rmse_deg": g.mean, "sd_rmse_deg": g.variance**0.5}
    for method, part in loso.groupby("methodology", sort=False):
        rows.append(ids | {"evaluation": "loso", "methodology": method, "n": len(part)})
        rows[-1] |= {
            "mean_rmse_deg": part["rmse_deg"].mean(),
            "sd_rmse_deg": part["rmse_deg"].std(),
        }
    return rows


def real_tables(
    metrics: Mapping[str, pd.DataFrame],
    cross: Mapping[str, pd.DataFrame],
    generic: Mapping[str, pd.DataFrame],
    /,
    *,
    cfg: SummariseRealSlice,
) -> tuple[dict[str, pd.DataFrame], dict[tuple[str, str, str], dict[str, Result]], str]:
    """Every table (``names.table_schemas_real``), the comparisons by (cohort, tasks,
    inputs), and the readable tables (markdown)."""
    tables, all_sets, text = {}, {}, ["# Tables of the study on real people", ""]
    overview, loso_all = [], []
    for cohort, tasks, inputs in cfg.comparisons:
        sets = comparison_sets(
            metrics[cohort], cross[cohort], generic[cohort], tasks=tasks, inputs=inputs, cfg=cfg
        )
        all_sets[(cohort, tasks, inputs)] = sets
        study1_sets = {k: v for k, v in sets.items() if not k.startswith("loso")}
        corr = correlation_table(
            metrics[cohort][metrics[cohort]["tasks"] == tasks], layers=cfg.layers, inputs=inputs
        )
        head = prefix(cohort, tasks, inputs)
        numbered = numbered_tables(
            corr, study1_sets, inputs=inputs, cross_inputs=[inputs], protocols=cfg.calibrations
        )
        tables |= {head + k: t.assign(table=head + k) for k, t in numbered.items()}
        loso = loso_rows(generic[cohort], tasks=tasks, inputs=inputs)
        loso_all.append(loso)
        overview += _overview_rows(sets, loso, {"cohort": cohort, "tasks": tasks, "inputs": inputs})
        text += [f"# {cohort}, task set {tasks}, inputs {inputs}", ""]
        text.append(tables_markdown(corr, study1_sets).split("\n", 2)[2])
        if f"loso_{inputs}" in sets:
            title = f"Leave-one-subject-out generic models, {inputs} inputs"
            text.append(format_anova_markdown(sets[f"loso_{inputs}"], title=title))
    tables["overview"] = pd.DataFrame(overview).assign(table="overview")
    tables["loso_generic"] = pd.concat(loso_all, ignore_index=True).assign(table="loso_generic")
    tables["overview"]["n"] = tables["overview"]["n"].astype("int64")
    return tables, all_sets, "\n".join(text) + "\n"


def _p(p: float) -> str:
    return "< 0.001" if p < 0.001 else f"= {p:.3g}"


def contrast(result: Result) -> tuple[str, str]:
    """Who wins one comparison, and the sentence: the lowest mean, and whether Tukey HSD
    separates it from the best of the other family (synergy-space against direct)."""
    desc = result["descriptives"].set_index("group")["mean"]
    best = str(desc.idxmin())
    family = [g for g in desc.index if (g == "direct") != (best == "direct")]
    rival = min(family, key=lambda g: desc[g]) if family else None
    anova = result["anova"].loc["between"]
    tukey = result["tukey"]
    words = ", ".join(f"{g} {v:.2f}°" for g, v in desc.items())
    words += f"; F = {anova['f']:.2f}, p {_p(anova['p'])}"
    if rival is None:
        return best, words
    pair = tukey[
        ((tukey["group_1"] == best) & (tukey["group_2"] == rival))
        | ((tukey["group_1"] == rival) & (tukey["group_2"] == best))
    ]
    p, reject = float(pair["p_adj"].iloc[0]), bool(pair["reject"].iloc[0])
    words += f"; Tukey {best} vs {rival}: p {_p(p)}"
    winner = ("synergy" if best != "direct" else "direct") if reject else "neither"
    return winner, words


_EVAL = {
    "within": "within-subject (own models, later trials)",
    "cross_test": "cross-subject, `test` calibration",
    "cross_model": "cross-subject, `model` calibration",
    "cross_generic": "cross-subject, `generic` calibration",
    "loso": "leave-one-subject-out generic models",
}


def _cell(row: pd.Series | None) -> str:
    if row is None:
        return "—"
    return f"{row['mean_rmse_deg']:.2f}° ± {row['sd_rmse_deg']:.2f} (n = {int(row['n'])})"


def _side_by_side(overview: pd.DataFrame, cohort: str | None) -> list[str]:
    lines = [
        "| task set | inputs | evaluation | methodology | real people | synthetic cohort "
        "(its targets, same inputs) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    keys = ["inputs", "evaluation", "methodology"]
    theirs = overview[overview["cohort"] == cohort].set_index(keys) if cohort else pd.DataFrame()
    for row in overview[overview["cohort"] == DATABASE].itertuples():
        key = (row.inputs, row.evaluation, row.methodology)
        other = theirs.loc[key] if cohort and key in theirs.index else None
        lines.append(
            f"| {row.tasks} | {row.inputs} | {_EVAL[row.evaluation]} | {row.methodology} | "
            f"{_cell(pd.Series(row._asdict()))} | {_cell(other)} |"
        )
    return lines


def _verdicts(all_sets: Mapping[tuple[str, str, str], Mapping[str, Result]]) -> list[str]:
    lines = [
        "| cohort | task set | inputs | comparison | lower RMSE, Tukey-separated | numbers |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for (cohort, tasks, inputs), sets in all_sets.items():
        for key, result in sets.items():
            winner, words = contrast(result)
            what = key.replace(f"_{inputs}", "").replace("personalised", "within")
            lines.append(f"| {cohort} | {tasks} | {inputs} | {what} | {winner} | {words} |")
    return lines


def _answers(all_sets: Mapping[tuple[str, str, str], Mapping[str, Result]]) -> list[str]:
    lines = []
    for calibration, question in (
        ("", "Does synergy space beat direct estimation in transfer (`test` calibration)?"),
        ("_model", "With the `model` calibration (an amputee could have it), does direct win?"),
        ("_generic", "With the `generic` calibration, does direct win?"),
    ):
        found = []
        for (cohort, tasks, inputs), sets in all_sets.items():
            key = f"cross_{inputs}{calibration}"
            if key in sets:
                winner = contrast(sets[key])[0]
                found.append(f"{cohort} {tasks}/{inputs}: **{winner}**")
        if found:
            lines += [f"* {question} " + "; ".join(found) + "."]
    return lines


def summary_markdown(
    tables: Mapping[str, pd.DataFrame],
    all_sets: Mapping[tuple[str, str, str], Mapping[str, Result]],
    *,
    subjects: Mapping[str, int],
) -> str:
    """The summary: every evaluation's mean RMSE, real beside cohort, who wins where, and
    the issue's questions answered as measured."""
    cohort = next((c for c in subjects if c != DATABASE), None)
    lines = [
        "# The study on real people: summary",
        "",
        f"Real people: the UE_ADLdatabase, {subjects.get(DATABASE, 0)} adults, right arm "
        "(docs/real_people.md). Synthetic cohort: "
        + (f"protocol {cohort}, {subjects[cohort]} subjects" if cohort else "none")
        + ", through the same code (its one task set is its targets; it has no scapula). "
        "Trials 1-3 train, 4-5 test (the cohort: repetitions of each target). RMSE over "
        "el_x and el_y as study 1 computes it, √(mean of the two MSEs), degrees, mean ± SD "
        "over subjects (within, generic) or ordered subject pairs, own pairs included "
        "(cross-subject). The shoulder inputs are the database's three shoulder angles in "
        "its own convention.",
        "",
        "## Mean RMSE, real people beside the synthetic cohort",
        "",
        *_side_by_side(tables["overview"], cohort),
        "",
        "## Which methodology has the lower RMSE (one-way ANOVA, Tukey HSD)",
        "",
        "`synergy`: a synergy-space methodology has the lowest mean and Tukey HSD separates "
        "it from direct estimation; `direct`: the reverse; `neither`: Tukey does not "
        "separate the best of the two families.",
        "",
        *_verdicts(all_sets),
        "",
        "## The issue's questions, as measured",
        "",
        *_answers(all_sets),
    ]
    return "\n".join(lines) + "\n"
