# Stage study1 (SPEC §6): per-subject LSTM grids, cross-subject transfer, statistics.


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
    conda:
        "../envs/study1.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        cfg=S1_TRAIN_CFG,
        seed=config["seed"],
    script:
        "../workflow_scripts/train_study1.py"


rule cross_subject_study1:
    input:
        models=[
            f"results/study1/{s}/models/{m}_M{S1['cross_subject']['layers']}_I{i}.pt"
            for s in S1_SUBJECTS
            for m in S1["methodologies"]
            for i in S1["cross_subject"]["inputs"]
        ],
        feature_scaling=expand(
            "results/study1/{subject}/feature_scaling.parquet", subject=S1_SUBJECTS
        ),
        weights=expand(
            f"results/synergies/{S1['protocol']}/{{subject}}/weights.parquet",
            subject=S1_SUBJECTS,
        ),
        test=expand(
            f"results/preprocess/{S1['protocol']}/{{subject}}/{S1['test_session']}"
            ".movements.parquet",
            subject=S1_SUBJECTS,
        ),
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
        cfg={
            "subjects": S1_SUBJECTS,
            **{k: S1[k] for k in ("methodologies", "window", "cross_subject")},
        },
    script:
        "../workflow_scripts/cross_subject_study1.py"


rule statistics_study1:
    input:
        metrics=expand("results/study1/{subject}/metrics.parquet", subject=S1_SUBJECTS),
        cross="results/study1/cross_subject.parquet",
        predictions=f"results/study1/{S1_TRACE}/predictions.parquet",
        code=script_code("statistics_study1.py"),
    output:
        tables=expand("results/study1/tables/{name}.parquet", name=S1_TABLES),
        csv=expand("results/study1/tables/{name}.csv", name=S1_TABLES),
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
        cfg={
            "alpha": S1["alpha"],
            "cross_subject": S1["cross_subject"],
            "synthetic": SYNTHETIC,
        },
    script:
        "../workflow_scripts/statistics_study1.py"


rule study1:
    input:
        rules.statistics_study1.output if S1["protocol"] in PROTOCOLS else [],
