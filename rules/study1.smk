# Stage study1 (SPEC §6): per-subject LSTM grids, cross-subject transfer, statistics.

from synergy_elbow.studies.study1 import names as names1
from synergy_elbow.studies.study1.slices import (
    CrossSubjectStudy1Slice,
    StatisticsStudy1Slice,
    TrainStudy1Slice,
)

S1 = config["study1"]
S1_SUBJECTS = elbow_subjects(S1["protocol"]) if S1["protocol"] in PROTOCOLS else []
S1_TRACE = S1["trace_subject"] or (S1_SUBJECTS[0] if S1_SUBJECTS else "none")
S1_MODELS = names1.model_names(S1["methodologies"], S1["layers"], S1["inputs"])
S1_TABLES = names1.table_names(
    S1["cross_subject"]["inputs"], S1["cross_subject"]["protocols"]
)


rule train_study1:
    input:
        unpack(study1_inputs),
        code=script_code("train_study1.py"),
    output:
        models=expand("results/study1/{{subject}}/models/{name}.pt", name=S1_MODELS),
        metrics="results/study1/{subject}/metrics.parquet",
        predictions="results/study1/{subject}/predictions.parquet",
        history="results/study1/{subject}/history.parquet",
        feature_scaling="results/study1/{subject}/feature_scaling.parquet",
        bars=as_report(
            "results/study1/{subject}/rmse_bars.png",
            caption="../report/study1_rmse_bars.rst",
            category="Study 1",
            subcategory="RMSE of every scenario",
        ),
    log:
        "results/logs/study1/train_study1/{subject}.log",
    benchmark:
        "results/benchmarks/study1/train_study1/{subject}.tsv"
    # long jobs: started as soon as they can be, so that none is left for the end
    priority: 20
    conda:
        "../envs/study1.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        cfg=TrainStudy1Slice.of(config),
        seed=config["seed"],
    script:
        "../workflow_scripts/train_study1.py"


rule cross_subject_study1:
    input:
        unpack(lambda w: cross_subject_inputs()),
        code=script_code("cross_subject_study1.py"),
    output:
        table="results/study1/cross_subject.parquet",
        csv="results/study1/cross_subject.csv",
    log:
        "results/logs/study1/cross_subject_study1.log",
    conda:
        "../envs/study1.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=20,
    params:
        cfg=CrossSubjectStudy1Slice.of(config, subjects=S1_SUBJECTS),
    script:
        "../workflow_scripts/cross_subject_study1.py"


rule statistics_study1:
    input:
        metrics=expand("results/study1/{subject}/metrics.parquet", subject=S1_SUBJECTS),
        cross="results/study1/cross_subject.parquet",
        predictions=f"results/study1/{S1_TRACE}/predictions.parquet",
        code=script_code("statistics_study1.py"),
    output:
        **table_outputs("results/study1/tables", S1_TABLES),
        markdown=as_report(
            "results/study1/tables/tables.md",
            caption="../report/study1_tables.rst",
            category="Study 1",
        ),
        summary=as_report(
            "results/study1/summary.md",
            caption="../report/study1_summary.rst",
            category="Study 1",
        ),
        boxes=as_report(
            "results/study1/cross_subject_boxes.png",
            caption="../report/study1_boxes.rst",
            category="Study 1",
        ),
        traces=as_report(
            "results/study1/traces.png",
            caption="../report/study1_traces.rst",
            category="Study 1",
        ),
    log:
        "results/logs/study1/statistics_study1.log",
    conda:
        "../envs/study1.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        cfg=StatisticsStudy1Slice.of(config, synthetic=SYNTHETIC),
    script:
        "../workflow_scripts/statistics_study1.py"


rule study1:
    input:
        rules.statistics_study1.output if S1["protocol"] in PROTOCOLS else [],
