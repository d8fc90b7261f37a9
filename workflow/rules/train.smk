# Training: one job per (arch, n, seed), after the MLflow store exists.


rule mlflow_init:
    # Creates the tracking database and experiment once, so the parallel trainings never
    # race to create the SQLite schema.
    output:
        tracking="results/mlflow/experiment.json",
    log:
        "logs/mlflow_init.log",
    benchmark:
        "benchmarks/mlflow_init.tsv"
    params:
        uri=TRACKING_URI,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../../envs/report.yaml"
    shell:
        "softarm report init-tracking --uri {params.uri:q} --out {output.tracking} > {log} 2>&1"


rule train_config:
    # Rewritten only when its params change, so a hyperparameter edit reruns the trainings
    # (through this input) and nothing else.
    output:
        config="results/config/train.yaml",
    log:
        "logs/train_config.log",
    benchmark:
        "benchmarks/train_config.tsv"
    params:
        cfg=train_config_json(),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../../envs/report.yaml"
    shell:
        "softarm report write-config --json {params.cfg:q} --out {output.config} > {log} 2>&1"


rule train:
    input:
        config=rules.train_config.output.config,
        tracking=rules.mlflow_init.output.tracking,
    output:
        # A directory output is cleared before the job, so a rerun never resumes from
        # checkpoints of other hyperparameters.
        checkpoints=directory(f"{RUN}/checkpoints"),
        metrics=f"{RUN}/metrics.parquet",
        summary=f"{RUN}/train_summary.json",
    log:
        "logs/train/{arch}_n{n}_seed{seed}.log",
    benchmark:
        "benchmarks/train/{arch}_n{n}_seed{seed}.tsv"
    params:
        run=RUN,
        budget=BUDGET,
        uri=TRACKING_URI,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=TRAIN_RUNTIME,
    conda:
        "../../envs/learn.yaml"
    shell:
        "OMP_NUM_THREADS={threads} MKL_NUM_THREADS={threads} MLFLOW_TRACKING_URI={params.uri:q} "
        "softarm train --arch {wildcards.arch} --n {wildcards.n} --seed {wildcards.seed} "
        "--budget {params.budget} --config {input.config} --out {params.run} --no-progress > {log} 2>&1"


rule ingest_training:
    input:
        metrics=rules.train.output.metrics,
    output:
        training=directory("results/lake/training/arch={arch}/n={n}/seed={seed}"),
    log:
        "logs/ingest_training/{arch}_n{n}_seed{seed}.log",
    benchmark:
        "benchmarks/ingest_training/{arch}_n{n}_seed{seed}.tsv"
    params:
        run=lambda w, input: os.path.dirname(input.metrics),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../../envs/report.yaml"
    shell:
        "softarm lake ingest-training --run {params.run} --arch {wildcards.arch} --n {wildcards.n} "
        "--seed {wildcards.seed} --out results/lake > {log} 2>&1"
