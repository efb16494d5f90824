"""Rule amputee_study3: the generic models on an amputee without elbow data (SPEC §8)."""

from synergy_elbow.figures_study3 import plot_amputee
from synergy_elbow.logs import configure_logging
from synergy_elbow.study3_eval import amputee_validation, load_subject
from synergy_elbow.tables import write_table
from synergy_elbow.tracking import log_run


def main(smk) -> None:
    configure_logging(smk.log[0])
    cfg, subject = smk.params.cfg, smk.wildcards.subject
    amputee = load_subject(subject, smk.input.movements, smk.input.meta, cfg=cfg)
    names, n = cfg["subjects"], len(smk.input.healthy) // len(cfg["subjects"])
    healthy = [
        load_subject(
            name, smk.input.healthy[i * n : (i + 1) * n], smk.input.healthy_meta[i], cfg=cfg
        )
        for i, name in enumerate(names)
    ]
    result = amputee_validation(smk.input.models, amputee, healthy, radius_m=cfg["radius_m"])
    write_table(result["touch"], smk.output.touch, "study3_touch", config=cfg)
    write_table(result["similarity"], smk.output.similarity, "study3_similarity", config=cfg)
    plot_amputee(
        result["paths"],
        result["average"],
        amputee.targets,
        smk.output.figure,
        subject=subject,
        radius_m=cfg["radius_m"],
    )
    touch = result["touch"]
    touched = touch[touch["subject"] == subject].groupby(["model", "inputs"])["touched"]
    log_run(
        stage="study3",
        rule="amputee_study3",
        wildcards={"subject": subject},
        params=cfg,
        metrics={f"touched.{m}_{i}": float(v) for (m, i), v in touched.sum().items()},
        artifacts=[smk.output.figure],
    )


if __name__ == "__main__":
    main(snakemake)  # noqa: F821  (injected by Snakemake)
