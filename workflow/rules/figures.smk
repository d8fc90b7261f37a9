# Figures: each reads only the lake partitions it plots. All but render (which simulates) are
# local rules: on a cluster they run where snakemake runs, seconds of reading not worth a queued job.


rule figure_training_curves:
    input:
        training=learner_runs(TRAINING),
        curves=learner_runs(CURVE),
        # The scripted controller's nominal episodes: the reference line of the success row.
        scripted=scripted_evals(["nominal"]),
    output:
        figure=report_figure("training_curves.png", "training_curves"),
    log:
        job_log("figures/training_curves"),
    benchmark:
        job_benchmark("figures/training_curves")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        lake=input_lake,
        curves=input_curves,
        grid=GRID_FILTER,
    shell:
        "softarm report training-curves --lake {params.lake} --curves {params.curves} "
        "{params.grid} --figure {output.figure} > {log} 2>&1"


rule figure_metric_vs_n:
    input:
        episodes=final_evals(),
    output:
        figure=report_figure("metric_vs_n.png", "metric_vs_n"),
    log:
        job_log("figures/metric_vs_n"),
    benchmark:
        job_benchmark("figures/metric_vs_n")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        lake=input_lake,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    shell:
        "softarm report metric-vs-n --lake {params.lake} {params.grid} --n-boot {params.n_boot} "
        "--figure {output.figure} > {log} 2>&1"


rule figure_paper_comparison:
    input:
        episodes=final_evals(["nominal"], baselines=False),
    output:
        figure=report_figure("paper_comparison.png", "paper_comparison"),
    log:
        job_log("figures/paper_comparison"),
    benchmark:
        job_benchmark("figures/paper_comparison")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        lake=input_lake,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    shell:
        "softarm report paper-comparison --lake {params.lake} {params.grid} "
        "--n-boot {params.n_boot} --figure {output.figure} > {log} 2>&1"


rule figure_settling_time:
    input:
        episodes=final_evals(["disturbance"]),
        config=ENV_CONFIG,
    output:
        figure=report_figure("settling_time.png", "settling_time"),
    log:
        job_log("figures/settling_time"),
    benchmark:
        job_benchmark("figures/settling_time")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        lake=input_lake,
        grid=GRID_FILTER,
    shell:
        "softarm report settling-time --lake {params.lake} --config {input.config} {params.grid} "
        "--figure {output.figure} > {log} 2>&1"


rule figure_snapshots:
    input:
        steps=expand(STEPS, arch=ARCHS, n=RENDER_N, seed=SEEDS[0], scenario="nominal"),
        config=ENV_CONFIG,
    output:
        figure=report_figure("snapshots.png", "snapshots"),
    log:
        job_log("figures/snapshots"),
    benchmark:
        job_benchmark("figures/snapshots")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        lake=input_lake,
        render_n=RENDER_N,
        seed=SEEDS[0],
    shell:
        "softarm report snapshots --lake {params.lake} --config {input.config} "
        "--n {params.render_n} --seeds {params.seed} --snapshot-n {params.render_n} --figure {output.figure} > {log} 2>&1"


rule render:
    input:
        checkpoint=expand(str(RUN.checkpoint(FINAL_UPDATE)), seed=SEEDS[0], allow_missing=True),
        config=ENV_CONFIG,
    output:
        gif=report_figure("episode_{arch}_n{n}.gif", "episode", category="Animations"),
    log:
        job_log("render/{arch}_n{n}"),
    benchmark:
        job_benchmark("render/{arch}_n{n}")
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        eval_seed=EVAL_SEED,
        deterministic=DETERMINISTIC,
    shell:
        "OMP_NUM_THREADS={threads} softarm render --checkpoint {input.checkpoint} --scenario nominal "
        "--eval-seed {params.eval_seed} {params.deterministic} --config {input.config} --out {output.gif} > {log} 2>&1"
