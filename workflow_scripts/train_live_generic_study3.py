"""Rule train_live_generic_study3: a generic model trained on the live path's inputs."""

from synergy_elbow.jobserver import hand_over

if __name__ == "__main__":  # run by Snakemake: in the warm job server, if one is up
    hand_over(snakemake)  # noqa: F821

from synergy_elbow.logs import configure_logging
from synergy_elbow.studies.study3.data import space_from_tables
from synergy_elbow.studies.study3.names import GENERIC
from synergy_elbow.studies.study3.slices import TrainStudy3Slice
from synergy_elbow.studies.study3.train import train_input_sets, training_children
from synergy_elbow.tables import read_table, write_table
from synergy_elbow.tracking import log_run, run_script


def main(smk) -> None:
    configure_logging(smk.log[0])
    cfg = TrainStudy3Slice.model_validate(smk.params.cfg)
    kind = smk.wildcards.kind
    space = space_from_tables(
        read_table(smk.input.weights, "synergy_weights"), read_table(smk.input.scaling, "scaling")
    )
    paths = dict(zip(cfg.inputs, smk.output.models, strict=True))
    tables = train_input_sets(
        read_table(smk.input.targets, "movements"),
        space,
        cfg=cfg,
        kind=kind,
        model_subject=GENERIC,
        seed=smk.params.seed,
        model_path=paths,
        inputs_data=read_table(smk.input.data, "movements"),
        input_filter="causal",
    )
    out, inputs = smk.output, [smk.input.data, smk.input.targets, smk.input.weights]
    write_table(tables["training"], out.training, "study3_training", config=cfg, inputs=inputs)
    write_table(tables["history"], out.history, "study3_history", config=cfg, inputs=inputs)
    log_run(
        stage="study3",
        rule="train_live_generic_study3",
        wildcards={"kind": kind},
        params=cfg,
        metrics={"train_s_total": float(tables["training"]["train_s"].sum())},
        children=training_children(tables["training"], paths, cfg),
    )


if __name__ == "__main__":
    run_script(main, snakemake)  # noqa: F821  (injected by Snakemake)
