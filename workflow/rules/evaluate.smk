# Evaluation: every checkpoint (learning curves, one job per training to pay the start-up
# once), the final checkpoint in each scenario, and the baselines per (n, scenario). The jobs
# write the lake only; rule mlflow_evaluations logs them all to MLflow in one process. It and
# env_config are local rules (seconds; on a cluster, no queued job of their own).


rule env_config:
    output:
        config=ENV_CONFIG,
    log:
        job_log("env_config"),
    benchmark:
        job_benchmark("env_config")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=500,
        runtime=5,
    params:
        cfg=env_config_json(),
    shell:
        "softarm workflow write-config --mapping {params.cfg:q} --out {output.config} > {log} 2>&1"


rule evaluate_curve:
    input:
        # The final checkpoint is written last, so every earlier one exists too.
        final=rules.train.output.final,
        config=rules.env_config.output.config,
        tracking=rules.mlflow_init.output.tracking,
    output:
        # A lake of its own: the nominal evaluation of the last checkpoint would otherwise
        # share a partition with rule evaluate's.
        episodes=directory(CURVE),
    log:
        job_log("evaluate_curve/{arch}_n{n}_seed{seed}"),
    benchmark:
        job_benchmark("evaluate_curve/{arch}_n{n}_seed{seed}")
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=3000,
        runtime=60,
    params:
        curves=output_lake,
        run=run_dir,
        episodes=EVAL_BUDGET.curve_episodes,
        every=EVAL_BUDGET.curve_every,
        eval_seed=EVAL_SEED,
        deterministic=DETERMINISTIC,
        uri=TRACKING_URI,
    shell:
        "OMP_NUM_THREADS={threads} MLFLOW_TRACKING_URI={params.uri:q} "
        "softarm evaluate-curve --run {params.run} --n {wildcards.n} --scenario nominal "
        "--episodes {params.episodes} --every {params.every} --eval-seed {params.eval_seed} --seed-label {wildcards.seed} "
        "--step-episodes 0 {params.deterministic} --config {input.config} --out {params.curves} --quiet --no-mlflow > {log} 2>&1"


rule evaluate:
    input:
        checkpoint=rules.train.output.final,
        config=rules.env_config.output.config,
        tracking=rules.mlflow_init.output.tracking,
    output:
        episodes=directory(EPISODES),
        steps=directory(STEPS),
        # The mean action, in a lake of its own (run in this job to pay the start-up once): over
        # the same drawn episodes where the task is drawn; with a fixed start, target, impulse and
        # failure every such episode is the same, and one per cell says it all.
        mean_action=directory(MEAN_ACTION_EPISODES),
    log:
        job_log("evaluate/{arch}_n{n}_seed{seed}_{scenario}"),
    benchmark:
        job_benchmark("evaluate/{arch}_n{n}_seed{seed}_{scenario}")
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=3000,
        runtime=120,
    params:
        lake=output_lake,
        mean_action=output_mean_action,
        episodes=EVAL_BUDGET.episodes,
        step_episodes=EVAL_BUDGET.step_episodes,
        eval_seed=EVAL_SEED,
        deterministic=DETERMINISTIC,
        uri=TRACKING_URI,
    shell:
        "OMP_NUM_THREADS={threads} MLFLOW_TRACKING_URI={params.uri:q} "
        "softarm evaluate --checkpoint {input.checkpoint} --arch {wildcards.arch} --n {wildcards.n} "
        "--scenario {wildcards.scenario} --episodes {params.episodes} --step-episodes {params.step_episodes} "
        "--eval-seed {params.eval_seed} --seed-label {wildcards.seed} {params.deterministic} "
        "--config {input.config} --out {params.lake} --mean-action-out {params.mean_action} --quiet --no-mlflow > {log} 2>&1"


rule evaluate_baseline:
    input:
        config=rules.env_config.output.config,
        tracking=rules.mlflow_init.output.tracking,
    output:
        episodes=directory(BASELINE_EPISODES),
        steps=directory(BASELINE_STEPS),
    log:
        job_log("evaluate_baseline/{policy}_n{n}_{scenario}"),
    benchmark:
        job_benchmark("evaluate_baseline/{policy}_n{n}_{scenario}")
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=60,
    params:
        lake=output_lake,
        episodes=EVAL_BUDGET.baseline_episodes,
        step_episodes=EVAL_BUDGET.step_episodes,
        eval_seed=EVAL_SEED,
        uri=TRACKING_URI,
    shell:
        "MLFLOW_TRACKING_URI={params.uri:q} "
        "softarm evaluate --policy {wildcards.policy} --n {wildcards.n} --scenario {wildcards.scenario} "
        "--episodes {params.episodes} --step-episodes {params.step_episodes} --eval-seed {params.eval_seed} "
        "--seed-label 0 --config {input.config} --out {params.lake} --quiet --no-mlflow > {log} 2>&1"


rule mlflow_evaluations:
    # One MLflow run per evaluated cell, nested under its training run: one store connection
    # for the whole workflow instead of one per evaluation job.
    input:
        episodes=final_evals(),
        curves=learner_runs(CURVE),
        summaries=learner_runs(str(RUN.summary)),
        tracking=rules.mlflow_init.output.tracking,
    output:
        runs=str(WF.mlflow_evaluations),
    log:
        job_log("mlflow_evaluations"),
    benchmark:
        job_benchmark("mlflow_evaluations")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        lake=input_lake,
        curves=input_curves,
        uri=TRACKING_URI,
        runs=lambda wildcards: str(RUN),
    shell:
        "MLFLOW_TRACKING_URI={params.uri:q} softarm lake log-mlflow --lake {params.lake} --lake {params.curves} "
        "--runs {params.runs:q} --out {output.runs} > {log} 2>&1"
