# Training: one job per (arch, n, seed), after the MLflow store exists. The config writers, the
# store's set-up and the ingest are local rules (seconds; on a cluster, no queued job of their own).


rule mlflow_init:
    # Creates the tracking database and experiment (tagged so `mlflow ui` shows the runs) once,
    # so the parallel trainings never race to create the SQLite schema. A bad or unreachable
    # store costs one warning in the log, never a failed job.
    output:
        tracking=str(WF.tracking),
    log:
        job_log("mlflow_init"),
    benchmark:
        job_benchmark("mlflow_init")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        uri=TRACKING_URI,
    shell:
        "softarm workflow init-tracking --uri {params.uri:q} --out {output.tracking} > {log} 2>&1"


rule train_config:
    # Rewritten only when its params change, so a hyperparameter edit reruns the trainings
    # (through this input) and nothing else.
    output:
        config=str(WF.train_config),
    log:
        job_log("train_config"),
    benchmark:
        job_benchmark("train_config")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=500,
        runtime=5,
    params:
        cfg=train_config_json(),
    shell:
        "softarm workflow write-config --mapping {params.cfg:q} --out {output.config} > {log} 2>&1"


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
        job_log("train/{arch}_n{n}_seed{seed}"),
    benchmark:
        str(WF.train_benchmark())
    priority: train_priority
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=4000,
        runtime=TRAIN_RUNTIME,
        # A resource, not a param: changing it must not rerun finished trainings.
        checkpoint_minutes=config["checkpoint_minutes"],
    params:
        run=run_dir,
        budget=BUDGET,
        uri=TRACKING_URI,
    shell:
        # exec: the trainer itself gets a SIGTERM (Slurm time limit, preemption), with no shell
        # in between that would exit first and have the job step killed before the checkpoint.
        "OMP_NUM_THREADS={threads} MKL_NUM_THREADS={threads} MLFLOW_TRACKING_URI={params.uri:q} "
        "exec softarm train --arch {wildcards.arch} --n {wildcards.n} --seed {wildcards.seed} "
        "--budget {params.budget} --config {input.config} --out {params.run} "
        "--checkpoint-minutes {resources.checkpoint_minutes} --no-progress > {log} 2>&1"


rule ingest_training:
    input:
        metrics=rules.train.output.metrics,
        summary=rules.train.output.summary,
    output:
        training=directory(TRAINING),
        provenance=directory(PROVENANCE),
    log:
        job_log("ingest_training/{arch}_n{n}_seed{seed}"),
    benchmark:
        job_benchmark("ingest_training/{arch}_n{n}_seed{seed}")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        lake=output_lake,
        run=run_dir,
    shell:
        "softarm lake ingest-training --run {params.run} --arch {wildcards.arch} --n {wildcards.n} "
        "--seed {wildcards.seed} --out {params.lake} > {log} 2>&1"
