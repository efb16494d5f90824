"""Rule train_study2: one CNN-LSTM of study 2 (SPEC §7), scored on whom it is tested on."""

import logging

import pandas as pd

from synergy_elbow.logs import configure_logging
from synergy_elbow.study1_grid import model_seed
from synergy_elbow.study2 import (
    SCENARIO,
    fit_elbow_model,
    parse_model,
    predict_elbow,
    reach_arm,
    reach_errors,
    score_predictions,
    training_data,
)
from synergy_elbow.tables import read_table, read_tables, write_table
from synergy_elbow.tracking import log_run
from synergy_elbow.train import TrainConfig, progress_logger, save_model


def _training_averages(paths, session: str) -> pd.DataFrame:
    """The averages of the training session (the DRL rollout has one session only)."""
    averages = read_tables(paths, "averages")
    return averages[(averages["session"] == session) | (averages["subject"] == "DRL")]


def main(smk) -> None:
    configure_logging(smk.log[0])
    cfg, name = smk.params.cfg, smk.wildcards.model
    kind, subject = parse_model(name)
    columns = [*cfg["inputs"], "el_x", "el_y"]
    inp = smk.input
    averages = getattr(inp, "averages", None)
    movements = getattr(inp, "movements", None)
    drl = getattr(inp, "drl_movements", None)
    sequences = training_data(
        kind,
        columns=columns,
        averages=_training_averages(averages, cfg["train_session"]) if averages else None,
        movements=read_table(movements, "movements") if movements else None,
        drl_movements=read_table(drl, "movements") if drl else None,
        human_avg=cfg["human_avg"],
        scenario_b=cfg["scenario_b"],
    )
    seed = model_seed(smk.params.seed, subject, name)
    fitted = fit_elbow_model(
        sequences,
        inputs=cfg["inputs"],
        window=cfg["window"],
        network=cfg["network"],
        training=cfg["training"],
        seed=seed,
        progress=progress_logger(name, TrainConfig(**cfg["training"]), log=logging.info),
    )
    save_model(smk.output.model, fitted.model, fitted.spec, fitted.extra)
    keys = {"model": name, "kind": kind, "scenario": SCENARIO[kind], "model_subject": subject}
    metrics, reach, traces = [], [], []
    arm = reach_arm()
    for path in inp.test:
        test = read_table(path, "movements")
        who = str(test["subject"].iloc[0])
        predicted = predict_elbow(fitted.model, fitted.extra, test)
        metrics.append(score_predictions(predicted, **keys, test_subject=who))
        reach.append(reach_errors(predicted, arm).assign(**keys, test_subject=who))
        traces.append(
            predicted.drop(columns=["protocol", "subject", "session"]).assign(test_subject=who)
        )
    result = fitted.result
    metrics = pd.concat(metrics, ignore_index=True).assign(
        epochs=result.epochs_run,
        best_epoch=result.best_epoch,
        train_s=result.wall_s,
        n_windows=fitted.n_windows,
    )
    traces = pd.concat(traces, ignore_index=True).assign(model=name).astype({"target": "int64"})
    history = result.history.assign(model=name)
    for table, path, schema in (
        (metrics, smk.output.metrics, "study2_metrics"),
        (pd.concat(reach, ignore_index=True), smk.output.reach, "study2_reach"),
        (traces, smk.output.predictions, "study2_predictions"),
        (history, smk.output.history, "study2_history"),
    ):
        write_table(table, path, schema, config=cfg, inputs=list(inp.test))
    mean = metrics[(metrics["metric"] == "rmse_deg") & (metrics["dof"] == "mean")]
    log_run(
        stage="study2",
        rule="train_study2",
        wildcards={"model": name},
        params={**cfg, "seed": seed, "kind": kind, "model_subject": subject},
        metrics={
            "rmse_deg_mean": float(mean["value"].mean()),
            "epochs": float(result.epochs_run),
            "train_s": result.wall_s,
            "n_windows": float(fitted.n_windows),
        },
        artifacts=[smk.output.model],
    )


if __name__ == "__main__":
    main(snakemake)  # noqa: F821  (injected by Snakemake)
