# Stage preprocess (SPEC §4): check, filter and segment each recording; average per target.

from synergy_elbow.slices import AverageMovementsSlice, PreprocessRecordingSlice


rule preprocess_recording:
    input:
        unpack(raw_recording),
        code=script_code("preprocess_recording.py"),
    output:
        movements="results/preprocess/{protocol}/{subject}/{session}.movements.parquet",
    log:
        "results/logs/preprocess/preprocess_recording/{protocol}/{subject}/{session}.log",
    # the data stages first (see generate_recording)
    priority: 50
    conda:
        "../envs/preprocess.yaml"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        cfg=PreprocessRecordingSlice.of(config),
        importer={} if SYNTHETIC else config["data"]["importer"],
        required=required_columns,
    script:
        "../workflow_scripts/preprocess_recording.py"


rule average_movements:
    input:
        movements=subject_movements,
        code=script_code("average_movements.py"),
    output:
        averages="results/preprocess/{protocol}/{subject}/averages.parquet",
        scaling="results/preprocess/{protocol}/{subject}/scaling.parquet",
    log:
        "results/logs/preprocess/average_movements/{protocol}/{subject}.log",
    # the data stages first (see generate_recording)
    priority: 50
    conda:
        "../envs/preprocess.yaml"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        cfg=lambda wildcards: AverageMovementsSlice.of(
            config, protocol=wildcards.protocol
        ),
    script:
        "../workflow_scripts/average_movements.py"


rule preprocess:
    input:
        per_subject("results/preprocess/{protocol}/{subject}/averages.parquet"),
