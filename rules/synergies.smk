# Stage synergies (SPEC §5): per-subject PCA of the averaged, normalised movements.

from synergy_elbow.slices import FitSynergiesSlice, SummariseSynergiesSlice


rule fit_synergies:
    input:
        averages="results/preprocess/{protocol}/{subject}/averages.parquet",
        scaling="results/preprocess/{protocol}/{subject}/scaling.parquet",
        code=script_code("fit_synergies.py"),
    output:
        weights="results/synergies/{protocol}/{subject}/weights.parquet",
        activations="results/synergies/{protocol}/{subject}/activations.parquet",
        variance="results/synergies/{protocol}/{subject}/variance.parquet",
        reconstruction="results/synergies/{protocol}/{subject}/reconstruction.parquet",
        matrix=synergy_figures("matrix"),
        reconstruction_figures=synergy_figures("reconstruction"),
    log:
        "results/logs/synergies/fit_synergies/{protocol}/{subject}.log",
    # the data stages first (see generate_recording)
    priority: 50
    conda:
        "../envs/synergies.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        cfg=lambda wildcards: FitSynergiesSlice.of(config, protocol=wildcards.protocol),
    script:
        "../workflow_scripts/fit_synergies.py"


rule summarise_synergies:
    input:
        variance=lambda w: per_subject(
            "results/synergies/{protocol}/{subject}/variance.parquet",
            [w.protocol],
            True,
        ),
        reconstruction=lambda w: per_subject(
            "results/synergies/{protocol}/{subject}/reconstruction.parquet",
            [w.protocol],
            True,
        ),
        code=script_code("summarise_synergies.py"),
    output:
        table="results/synergies/{protocol}/summary.parquet",
        csv="results/synergies/{protocol}/summary.csv",
        markdown=report(
            "results/synergies/{protocol}/summary.md",
            caption="../report/synergy_summary.rst",
            category="Synergies",
        ),
    log:
        "results/logs/synergies/summarise_synergies/{protocol}.log",
    conda:
        "../envs/synergies.yaml"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        cfg=SummariseSynergiesSlice.of(config),
    script:
        "../workflow_scripts/summarise_synergies.py"


rule synergies:
    input:
        expand("results/synergies/{protocol}/summary.parquet", protocol=PROTOCOLS),
