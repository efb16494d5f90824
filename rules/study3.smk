# Stage study3 (SPEC §8): synergy-space CNN-LSTM P-Models, G-Model and G-Model-AVG on P3,
# offline and fingertip evaluation, the amputee validation and the real-time export.


rule train_pmodels_study3:
    input:
        movements=lambda w: s3_movements(w.subject),
        code=pkg("study3", "models", "train", "synergy", "preprocess", "tables"),
    output:
        models=expand(
            "results/study3/pmodels/{{subject}}/{inputs}.pt", inputs=S3_INPUTS
        ),
        training="results/study3/pmodels/{subject}/training.parquet",
        history="results/study3/pmodels/{subject}/history.parquet",
        weights="results/study3/pmodels/{subject}/weights.parquet",
        scaling="results/study3/pmodels/{subject}/scaling.parquet",
    log:
        "results/logs/study3/train_pmodels_study3/{subject}.log",
    benchmark:
        "results/benchmarks/study3/train_pmodels_study3/{subject}.tsv"
    conda:
        "../envs/study3.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        cfg=S3_TRAIN_CFG,
        seed=config["seed"],
    script:
        "../workflow_scripts/train_pmodels_study3.py"


rule generic_data_study3:
    input:
        movements=[f for s in S3_SUBJECTS for f in s3_movements(s, [S3_TRAIN_SESSION])],
        code=pkg("study3", "synergy", "preprocess", "figures", "tables"),
    output:
        weights="results/study3/generic/weights.parquet",
        scaling="results/study3/generic/scaling.parquet",
        g_data="results/study3/generic/g_data.parquet",
        gavg_data="results/study3/generic/gavg_data.parquet",
        matrix=as_report(
            "results/study3/generic/synergy_matrix.png",
            caption="../report/study3_synergies.rst",
            category="Study 3",
        ),
    log:
        "results/logs/study3/generic_data_study3.log",
    conda:
        "../envs/study3.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        cfg=S3_TRAIN_CFG,
    script:
        "../workflow_scripts/generic_data_study3.py"


rule train_generic_study3:
    input:
        data="results/study3/generic/{model}_data.parquet",
        weights="results/study3/generic/weights.parquet",
        scaling="results/study3/generic/scaling.parquet",
        code=pkg("study3", "models", "train", "synergy", "preprocess", "tables"),
    output:
        models=expand("results/study3/models/{{model}}_{inputs}.pt", inputs=S3_INPUTS),
        training="results/study3/models/{model}.training.parquet",
        history="results/study3/models/{model}.history.parquet",
    log:
        "results/logs/study3/train_generic_study3/{model}.log",
    benchmark:
        "results/benchmarks/study3/train_generic_study3/{model}.tsv"
    wildcard_constraints:
        model="g|gavg",
    conda:
        "../envs/study3.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        cfg=S3_TRAIN_CFG,
        seed=config["seed"],
    script:
        "../workflow_scripts/train_generic_study3.py"


rule evaluate_study3:
    input:
        pmodels=[
            f"results/study3/pmodels/{s}/{i}.pt"
            for s in S3_SUBJECTS
            for i in S3_INPUTS
        ],
        generic=S3_GENERIC_MODELS,
        movements=[f for s in S3_SUBJECTS for f in s3_movements(s)],
        meta=[s3_meta(s) for s in S3_SUBJECTS],
        code=pkg(
            "study3",
            "study3_eval",
            "study3_reach",
            "figures_study3",
            "kinematics",
            "tables",
        ),
    output:
        metrics="results/study3/evaluation/metrics.parquet",
        predictions="results/study3/evaluation/predictions.parquet",
        fingertip="results/study3/evaluation/fingertip.parquet",
        touch="results/study3/evaluation/touch.parquet",
        traces=as_report(
            "results/study3/evaluation/traces.png",
            caption="../report/study3_traces.rst",
            category="Study 3",
        ),
        boxes=as_report(
            "results/study3/evaluation/pmodel_boxes.png",
            caption="../report/study3_boxes.rst",
            category="Study 3",
        ),
        accuracy=as_report(
            "results/study3/evaluation/accuracy.png",
            caption="../report/study3_accuracy.rst",
            category="Study 3",
        ),
        fingertip_figure=as_report(
            "results/study3/evaluation/fingertip.png",
            caption="../report/study3_fingertip.rst",
            category="Study 3",
        ),
    log:
        "results/logs/study3/evaluate_study3.log",
    conda:
        "../envs/study3.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=20,
    params:
        cfg=S3_EVAL_CFG,
    script:
        "../workflow_scripts/evaluate_study3.py"


rule amputee_study3:
    input:
        models=S3_GENERIC_MODELS,
        movements=lambda w: s3_movements(w.subject, [S3_TRAIN_SESSION]),
        meta=lambda w: s3_meta(w.subject),
        healthy=[f for s in S3_SUBJECTS for f in s3_movements(s)],
        healthy_meta=[s3_meta(s) for s in S3_SUBJECTS],
        code=pkg("study3", "study3_eval", "study3_reach", "figures_study3", "tables"),
    output:
        touch="results/study3/amputee/{subject}/touch.parquet",
        similarity="results/study3/amputee/{subject}/similarity.parquet",
        figure=as_report(
            "results/study3/amputee/{subject}/fingertip.png",
            caption="../report/study3_amputee.rst",
            category="Study 3",
            subcategory="Amputee {subject}",
        ),
    log:
        "results/logs/study3/amputee_study3/{subject}.log",
    conda:
        "../envs/study3.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=10,
    params:
        cfg=S3_EVAL_CFG,
    script:
        "../workflow_scripts/amputee_study3.py"


rule export_study3:
    input:
        models=[f"results/study3/models/{n}.pt" for n in S3["export"]],
        movements=s3_export_movements(),
        code=pkg("study3", "study3_eval", "realtime", "tables"),
    output:
        models=[f"results/study3/export/{n}.ts" for n in S3["export"]],
        check="results/study3/export/check.parquet",
    log:
        "results/logs/study3/export_study3.log",
    conda:
        "../envs/study3.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        cfg={"export": S3["export"]},
    script:
        "../workflow_scripts/export_study3.py"


rule summarise_study3:
    input:
        metrics="results/study3/evaluation/metrics.parquet",
        touch="results/study3/evaluation/touch.parquet",
        training=[f"results/study3/pmodels/{s}/training.parquet" for s in S3_SUBJECTS]
        + [f"results/study3/models/{m}.training.parquet" for m in S3_GENERIC],
        amputee_touch=[f"results/study3/amputee/{s}/touch.parquet" for s in S3_AMPUTEES],
        similarity=[
            f"results/study3/amputee/{s}/similarity.parquet" for s in S3_AMPUTEES
        ],
        code=pkg("study3_summary", "tables"),
    output:
        tables=expand("results/study3/tables/{name}.parquet", name=S3_TABLES),
        csv=expand("results/study3/tables/{name}.csv", name=S3_TABLES),
        markdown=as_report(
            "results/study3/tables/tables.md",
            caption="../report/study3_tables.rst",
            category="Study 3",
        ),
        summary=as_report(
            "results/study3/summary.md",
            caption="../report/study3_summary.rst",
            category="Study 3",
        ),
    log:
        "results/logs/study3/summarise_study3.log",
    conda:
        "../envs/study3.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        cfg={
            "synthetic": SYNTHETIC,
            "radius_m": S3["touch_radius_m"],
            "amputees": S3_AMPUTEES,
        },
    script:
        "../workflow_scripts/summarise_study3.py"


rule study3:
    input:
        rules.summarise_study3.output if S3_ON else [],
        rules.export_study3.output if S3_ON else [],
