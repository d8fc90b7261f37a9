# Training: one job per (arch, n, seed), after the MLflow store exists. The config writers, the
# store's set-up and the ingest are local rules (seconds; on a cluster, no queued job of their own).


rule mlflow_init:
    localrule: True
    # Creates the tracking database and experiment (tagged so `mlflow ui` shows the runs) once,
    # so the parallel trainings never race to create the SQLite schema. A bad or unreachable
    # store costs one warning in the log, never a failed job.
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
        "../../envs/softarm.yaml"
    shell:
        "softarm workflow init-tracking --uri {params.uri:q} --out {output.tracking} > {log} 2>&1"


rule train_config:
    localrule: True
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
        "../../envs/softarm.yaml"
    shell:
        "softarm workflow write-config --json {params.cfg:q} --out {output.config} > {log} 2>&1"


rule train:
    input:
        config=rules.train_config.output.config,
        tracking=rules.mlflow_init.output.tracking,
    output:
        # Only the final checkpoint: Snakemake deletes a job's outputs before it runs it again,
        # and the earlier checkpoints and resume/ must survive a kill so that the rerun goes on
        # from them (softarm train sets them aside itself when they are of other settings).
        final=str(RUN.checkpoint(FINAL_UPDATE)),
        metrics=str(RUN.metrics),
        summary=str(RUN.summary),
    log:
        "logs/train/{arch}_n{n}_seed{seed}.log",
    benchmark:
        "benchmarks/train/{arch}_n{n}_seed{seed}.tsv"
    params:
        run=run_dir,
        budget=BUDGET,
        uri=TRACKING_URI,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=TRAIN_RUNTIME,
        # A resource, not a param: changing it must not rerun finished trainings.
        checkpoint_minutes=config["checkpoint_minutes"],
    priority: train_priority
    conda:
        "../../envs/softarm.yaml"
    shell:
        # exec: the trainer itself gets a SIGTERM (Slurm time limit, preemption), with no shell
        # in between that would exit first and have the job step killed before the checkpoint.
        "OMP_NUM_THREADS={threads} MKL_NUM_THREADS={threads} MLFLOW_TRACKING_URI={params.uri:q} "
        "exec softarm train --arch {wildcards.arch} --n {wildcards.n} --seed {wildcards.seed} "
        "--budget {params.budget} --config {input.config} --out {params.run} "
        "--checkpoint-minutes {resources.checkpoint_minutes} --no-progress > {log} 2>&1"


rule ingest_training:
    localrule: True
    input:
        metrics=rules.train.output.metrics,
    output:
        training=directory(TRAINING),
    log:
        "logs/ingest_training/{arch}_n{n}_seed{seed}.log",
    benchmark:
        "benchmarks/ingest_training/{arch}_n{n}_seed{seed}.tsv"
    params:
        lake=output_lake,
        run=run_dir,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm lake ingest-training --run {params.run} --arch {wildcards.arch} --n {wildcards.n} "
        "--seed {wildcards.seed} --out {params.lake} > {log} 2>&1"
