"""Rule statistics_study2: tables 3.x, figures 3.6-3.10 and the summary (SPEC §7)."""

from synergy_elbow.jobserver import hand_over

if __name__ == "__main__":  # run by Snakemake: in the warm job server, if one is up
    hand_over(snakemake)  # noqa: F821

import math

from synergy_elbow.io import read_meta
from synergy_elbow.logs import configure_logging
from synergy_elbow.studies.study2 import figures as fig
from synergy_elbow.studies.study2 import stats as st
from synergy_elbow.studies.study2.data import training_averages
from synergy_elbow.studies.study2.evaluate import similarity
from synergy_elbow.studies.study2.names import TABLE_SCHEMAS, parse_model
from synergy_elbow.studies.study2.slices import StatisticsStudy2Slice
from synergy_elbow.tables import read_table, read_tables, write_tables, write_text
from synergy_elbow.tracking import log_run, run_script


def _target_angles(meta: dict) -> dict[int, float]:
    cx, _, cz = meta["rest"]
    return {int(k): math.atan2(p[2] - cz, p[0] - cx) for k, p in meta["targets"].items()}


def main(smk) -> None:
    configure_logging(smk.log[0])
    cfg = StatisticsStudy2Slice.model_validate(smk.params.cfg)
    inp, out = smk.input, smk.output
    metrics = read_tables(inp.metrics, "study2_metrics")
    reach = read_tables(inp.reach, "study2_reach")
    averages = read_tables(inp.averages, "averages")
    train = training_averages(averages, session=cfg.train_session)
    sim = similarity(train, reference=cfg.subjects, columns=cfg.columns)
    tracking = read_table(inp.tracking, "study2_tracking")
    results = st.comparisons(metrics, alpha=cfg.alpha)
    tables = st.study2_tables(metrics, reach, sim, results)
    write_tables(tables, out, TABLE_SCHEMAS, config=cfg, inputs=inp.metrics)
    write_text(st.tables_markdown(tables), out.markdown)
    write_text(
        st.summary_markdown(
            metrics,
            reach,
            sim,
            tracking,
            results,
            synthetic=cfg.synthetic,
            max_mean_error_m=cfg.max_mean_error_m,
        ),
        out.summary,
    )
    traces = {
        parse_model(t["model"].iloc[0])[0]: t
        for t in (read_table(p, "study2_predictions") for p in inp.traces)
    }
    fig.plot_similarity(sim, out.similarity, dofs=cfg.columns)
    fig.plot_traces(traces, out.traces, subject=cfg.trace_subject)
    fig.plot_scenario_a_bars(tables["scenario_a"], out.bars)
    fig.plot_reach_polar(
        tables["reach"], out.polar, target_angle_rad=_target_angles(read_meta(inp.drl_meta))
    )
    fig.plot_scenario_b_boxes(metrics, out.boxes)
    a, t31 = tables["scenario_a"], tables["table_3_1"]
    log_run(
        stage="study2",
        rule="statistics_study2",
        params=cfg,
        metrics={
            "rmse_deg.DRL": float(a.loc[a["kind"] == "DRL", "rmse_deg_mean"].mean()),
            "rmse_deg.HumanAvg": float(a.loc[a["kind"] == "HumanAvg", "rmse_deg_mean"].mean()),
            "improvement_pct.mean": float(t31["improvement_pct"].mean()),
        },
        artifacts=[out.summary, out.similarity, out.bars, out.polar, out.boxes, out.traces],
    )


if __name__ == "__main__":
    run_script(main, snakemake)  # noqa: F821  (injected by Snakemake)
