# Stage study2 (SPEC §7): SAC motion cloning, DRL-Data, CNN-LSTM scenarios A and B.

from synergy_elbow.studies.study2 import names as names2
from synergy_elbow.studies.study2.names import (
    evaluated_on,
    model_names,
    training_sources,
)
from synergy_elbow.studies.study2.slices import (
    RolloutDrlSlice,
    StatisticsStudy2Slice,
    TrainSacSlice,
    TrainStudy2Slice,
)

S2 = config["study2"]
S2_ON = S2["protocol"] in PROTOCOLS
S2_SUBJECTS = elbow_subjects(S2["protocol"]) if S2_ON else []
S2_TRACE = S2["trace_subject"] or (S2_SUBJECTS[0] if S2_SUBJECTS else "none")
S2_TRAIN = config["preprocess"]["train_session"][S2["protocol"]]
S2_MODELS = model_names(S2_SUBJECTS) if S2_ON else []
S2_PRE = f"results/preprocess/{S2['protocol']}"
S2_RAW_DRL = f"{DRL_RAW}/{S2['protocol']}/{DRL_SUBJECT}/{DRL_SESSION}"


rule train_sac:
    input:
        code=script_code("train_sac.py"),
    output:
        policy="results/study2/drl/policy.zip",
        checkpoints=directory("results/study2/drl/checkpoints"),
        curve="results/study2/drl/learning_curve.parquet",
        figure=as_report(
            "results/study2/drl/learning_curve.png",
            caption="../report/study2_learning_curve.rst",
            category="Study 2",
            subcategory="DRL arm",
        ),
    log:
        "results/logs/study2/train_sac.log",
    benchmark:
        "results/benchmarks/study2/train_sac.tsv"
    # the longest job and the head of the longest chain (SAC -> DRL-Data -> scenario B):
    # it starts at once, not after the cohort (bench/bench_full.py's critical path)
    priority: 100
    conda:
        "../envs/study2.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=60,
    params:
        cfg=TrainSacSlice.of(config),
        seed=config["seed"],
    script:
        "../workflow_scripts/train_sac.py"


rule rollout_drl:
    input:
        policy=rules.train_sac.output.policy,
        code=script_code("rollout_drl.py"),
    output:
        csv=f"{S2_RAW_DRL}.csv",
        events=f"{S2_RAW_DRL}.events.csv",
        meta=f"{S2_RAW_DRL}.json",
        tracking="results/study2/drl/tracking.parquet",
        tracking_csv="results/study2/drl/tracking.csv",
        figure=as_report(
            "results/study2/drl/reach_paths.png",
            caption="../report/study2_reach_paths.rst",
            category="Study 2",
            subcategory="DRL arm",
        ),
    log:
        "results/logs/study2/rollout_drl.log",
    priority: 100
    conda:
        "../envs/study2.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        cfg=RolloutDrlSlice.of(config),
        seed=config["seed"],
    script:
        "../workflow_scripts/rollout_drl.py"


rule train_study2:
    input:
        unpack(study2_inputs),
        code=script_code("train_study2.py"),
    output:
        model="results/study2/models/{model}.pt",
        metrics="results/study2/scores/{model}.metrics.parquet",
        reach="results/study2/scores/{model}.reach.parquet",
        predictions="results/study2/scores/{model}.predictions.parquet",
        history="results/study2/scores/{model}.history.parquet",
    log:
        "results/logs/study2/train_study2/{model}.log",
    benchmark:
        "results/benchmarks/study2/train_study2/{model}.tsv"
    wildcard_constraints:
        model="DRL|(HumanAvg|Sparse|Hybrid)_[A-Za-z0-9-]+",
    # long jobs: started as soon as they can be, so that none is left for the end
    priority: 20
    conda:
        "../envs/study2.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        cfg=TrainStudy2Slice.of(config),
        seed=config["seed"],
    script:
        "../workflow_scripts/train_study2.py"


rule statistics_study2:
    input:
        metrics=expand("results/study2/scores/{model}.metrics.parquet", model=S2_MODELS),
        reach=expand("results/study2/scores/{model}.reach.parquet", model=S2_MODELS),
        traces=[
            f"results/study2/scores/{m}.predictions.parquet"
            for m in ("DRL", f"HumanAvg_{S2_TRACE}")
        ],
        averages=expand(
            f"{S2_PRE}/{{subject}}/averages.parquet",
            subject=S2_SUBJECTS + [DRL_SUBJECT],
        ),
        tracking=rules.rollout_drl.output.tracking,
        drl_meta=rules.rollout_drl.output.meta,
        code=script_code("statistics_study2.py"),
    output:
        **table_outputs("results/study2/tables", names2.TABLES),
        markdown=as_report(
            "results/study2/tables/tables.md",
            caption="../report/study2_tables.rst",
            category="Study 2",
        ),
        summary=as_report(
            "results/study2/summary.md",
            caption="../report/study2_summary.rst",
            category="Study 2",
        ),
        similarity=as_report(
            "results/study2/similarity.png",
            caption="../report/study2_similarity.rst",
            category="Study 2",
            subcategory="Figures",
        ),
        traces=as_report(
            "results/study2/traces.png",
            caption="../report/study2_traces.rst",
            category="Study 2",
            subcategory="Figures",
        ),
        bars=as_report(
            "results/study2/scenario_a_bars.png",
            caption="../report/study2_bars.rst",
            category="Study 2",
            subcategory="Figures",
        ),
        polar=as_report(
            "results/study2/reach_polar.png",
            caption="../report/study2_polar.rst",
            category="Study 2",
            subcategory="Figures",
        ),
        boxes=as_report(
            "results/study2/scenario_b_boxes.png",
            caption="../report/study2_boxes.rst",
            category="Study 2",
            subcategory="Figures",
        ),
    log:
        "results/logs/study2/statistics_study2.log",
    conda:
        "../envs/study2.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        cfg=StatisticsStudy2Slice.of(
            config, synthetic=SYNTHETIC, subjects=S2_SUBJECTS, trace_subject=S2_TRACE
        ),
    script:
        "../workflow_scripts/statistics_study2.py"


rule study2:
    input:
        rules.statistics_study2.output if S2_ON else [],
