# Aggregation of the lake into the tables. Each rule's inputs are exactly the partitions it
# reads, so building one table evaluates only the scenarios it shows. All are local rules: on a
# cluster they run where snakemake runs, seconds of reading not worth a queued job.


rule table_scenario1:
    input:
        **paper_table_inputs(["nominal"]),
    output:
        **paper_table_outputs("scenario1"),
    log:
        job_log("tables/scenario1"),
    benchmark:
        job_benchmark("tables/scenario1")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        **PAPER_TABLE_PARAMS,
    shell:
        "softarm report table --which scenario1 --lake {params.lake} --mean-action-lake {params.mean_action} "
        "--out {params.stem} "
        "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule table_scenario2_3:
    input:
        **paper_table_inputs(NON_NOMINAL),
    output:
        **paper_table_outputs("scenario2_3"),
    log:
        job_log("tables/scenario2_3"),
    benchmark:
        job_benchmark("tables/scenario2_3")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        **PAPER_TABLE_PARAMS,
    shell:
        "softarm report table --which scenario2_3 --lake {params.lake} --mean-action-lake {params.mean_action} "
        "--out {params.stem} "
        "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule improvement:
    # P(X beats Y) per (scenario, n) for one pair of ARCH_PAIRS, e.g. mappo_vs_ppo (the paper's).
    input:
        episodes=final_evals(baselines=False),
    output:
        md=report_table("{x}_vs_{y}.md", "improvement"),
        csv=f"{TABLES}/{{x}}_vs_{{y}}.csv",
        crossover=f"{TABLES}/{{x}}_vs_{{y}}.json",
        figure=report_figure("{x}_vs_{y}.png", "improvement"),
    log:
        job_log("tables/{x}_vs_{y}"),
    benchmark:
        job_benchmark("tables/{x}_vs_{y}")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        lake=input_lake,
        stem=output_stem,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    shell:
        "softarm report improvement --lake {params.lake} --pair {wildcards.x} {wildcards.y} --out {params.stem} "
        "--figure {output.figure} {params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule per_seed:
    input:
        episodes=final_evals(baselines=False),
        # The scripted controller's success: the dashed reference of the strip plot.
        scripted=scripted_evals(),
    output:
        md=report_table("seeds.md", "seeds"),
        csv=f"{TABLES}/seeds.csv",
        figure=report_figure("seeds.png", "seeds"),
    log:
        job_log("tables/seeds"),
    benchmark:
        job_benchmark("tables/seeds")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        lake=input_lake,
        stem=output_stem,
        grid=GRID_FILTER,
    shell:
        "softarm report seeds --lake {params.lake} --out {params.stem} --figure {output.figure} {params.grid} > {log} 2>&1"


rule aggregate:
    # rliable over training runs (one score per seed and n): IQM, mean, P(X > Y), profiles.
    input:
        episodes=final_evals(baselines=False),
        # The scripted controller: the reference every learner is ranked against, by its mean action.
        scripted=scripted_evals(),
        mean_action=mean_action_evals(SCENARIOS),
    output:
        md=report_table("aggregate.md", "aggregate"),
        csv=f"{TABLES}/aggregate.csv",
        improvement=f"{TABLES}/aggregate_improvement.csv",
        figure=report_figure("performance_profiles.png", "aggregate"),
    log:
        job_log("tables/aggregate"),
    benchmark:
        job_benchmark("tables/aggregate")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        lake=input_lake,
        mean_action=input_mean_action,
        stem=output_stem,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    shell:
        "softarm report aggregate --lake {params.lake} --mean-action-lake {params.mean_action} "
        "--out {params.stem} --figure {output.figure} {params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule sample_efficiency:
    # Every evaluated checkpoint against the env steps taken by then (the curves lake).
    input:
        training=learner_runs(TRAINING),
        curves=learner_runs(CURVE),
    output:
        md=report_table("sample_efficiency.md", "sample_efficiency"),
        csv=f"{TABLES}/sample_efficiency.csv",
        figure=report_figure("sample_efficiency.png", "sample_efficiency"),
    log:
        job_log("tables/sample_efficiency"),
    benchmark:
        job_benchmark("tables/sample_efficiency")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        lake=input_lake,
        curves=input_curves,
        stem=output_stem,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    shell:
        "softarm report sample-efficiency --lake {params.lake} --curves {params.curves} --out {params.stem} "
        "--figure {output.figure} {params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule training_cost:
    input:
        summaries=learner_runs(str(RUN.summary)),
    output:
        md=report_table("training_cost.md", "training_cost"),
        csv=f"{TABLES}/training_cost.csv",
        figure=report_figure("training_cost.png", "training_cost"),
    log:
        job_log("tables/training_cost"),
    benchmark:
        job_benchmark("tables/training_cost")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        stem=output_stem,
        # written by the train jobs next to their summaries (benchmark files are not outputs)
        benchmarks=learner_runs(str(WF.train_benchmark())),
    shell:
        "softarm report training-cost --summaries {input.summaries} --benchmarks {params.benchmarks} "
        "--out {params.stem} --figure {output.figure} > {log} 2>&1"


# The task family (env.task.target_mode: sampled): only then do the episodes have targets of their own.
if SAMPLED_TARGETS:

    rule workspace:
        # Per (scenario, arch, n) over training runs; success over (theta, phi) and vs the target's
        # distance from the rest tip in the nominal scenario (the first of the grid without it).
        input:
            episodes=final_evals(),
            config=ENV_CONFIG,
        output:
            md=report_table("workspace.md", "workspace"),
            csv=str(WF.table("workspace", "csv")),
            map=str(WF.table("workspace_map", "csv")),
            distance_csv=str(WF.table("workspace_distance", "csv")),
            figure=report_figure("workspace_success.png", "workspace"),
            distance=report_figure("workspace_distance.png", "workspace"),
        log:
            job_log("tables/workspace"),
        benchmark:
            job_benchmark("tables/workspace")
        localrule: True
        conda:
            SOFTARM_ENV
        resources:
            mem_mb=4000,
            runtime=30,
        params:
            lake=input_lake,
            stem=output_stem,
            grid=GRID_FILTER,
            n_boot=N_BOOT,
            scenario="nominal" if "nominal" in SCENARIOS else SCENARIOS[0],
        shell:
            "softarm report workspace --lake {params.lake} --config {input.config} --scenario {params.scenario} "
            "--out {params.stem} --figure {output.figure} --distance-figure {output.distance} "
            "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"
