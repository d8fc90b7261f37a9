# Figures: each reads only the lake partitions it plots. All but render (which simulates) are
# local rules: on a cluster they run where snakemake runs, seconds of reading not worth a queued job.

SCRIPTED_NOMINAL = (
    expand(BASELINE_EPISODES, policy="scripted", n=NS, scenario="nominal")
    if "scripted" in BASELINES and "nominal" in SCENARIOS
    else []
)


rule figure_training_curves:
    localrule: True
    input:
        training=learner_runs(TRAINING),
        curves=learner_runs(CURVE),
        # The scripted controller's nominal episodes: the reference line of the success row.
        scripted=SCRIPTED_NOMINAL,
    output:
        figure=report(f"{FIGURES}/training_curves.png", caption="../report/training_curves.rst",
                      category="Figures"),
    log:
        "logs/figures/training_curves.log",
    benchmark:
        "benchmarks/figures/training_curves.tsv"
    params:
        lake=input_lake,
        curves=input_curves,
        grid=GRID_FILTER,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report figure --which training-curves --lake {params.lake} --curves {params.curves} "
        "{params.grid} --out {output.figure} > {log} 2>&1"


rule figure_metric_vs_n:
    localrule: True
    input:
        episodes=final_evals(),
    output:
        figure=report(f"{FIGURES}/metric_vs_n.png", caption="../report/metric_vs_n.rst", category="Figures"),
    log:
        "logs/figures/metric_vs_n.log",
    benchmark:
        "benchmarks/figures/metric_vs_n.tsv"
    params:
        lake=input_lake,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report figure --which metric-vs-n --lake {params.lake} {params.grid} --n-boot {params.n_boot} "
        "--out {output.figure} > {log} 2>&1"


rule figure_paper_comparison:
    localrule: True
    input:
        episodes=final_evals(["nominal"], baselines=False),
    output:
        figure=report(f"{FIGURES}/paper_comparison.png", caption="../report/paper_comparison.rst",
                      category="Figures"),
    log:
        "logs/figures/paper_comparison.log",
    benchmark:
        "benchmarks/figures/paper_comparison.tsv"
    params:
        lake=input_lake,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report figure --which paper-comparison --lake {params.lake} {params.grid} "
        "--n-boot {params.n_boot} --out {output.figure} > {log} 2>&1"


rule figure_settling_time:
    localrule: True
    input:
        episodes=final_evals(["disturbance"]),
        config=ENV_CONFIG,
    output:
        figure=report(f"{FIGURES}/settling_time.png", caption="../report/settling_time.rst", category="Figures"),
    log:
        "logs/figures/settling_time.log",
    benchmark:
        "benchmarks/figures/settling_time.tsv"
    params:
        lake=input_lake,
        grid=GRID_FILTER,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report figure --which settling-time --lake {params.lake} --config {input.config} {params.grid} "
        "--out {output.figure} > {log} 2>&1"


rule figure_snapshots:
    localrule: True
    input:
        steps=expand(STEPS, arch=ARCHS, n=RENDER_N, seed=SEEDS[0], scenario="nominal"),
        config=ENV_CONFIG,
    output:
        figure=report(f"{FIGURES}/snapshots.png", caption="../report/snapshots.rst", category="Figures"),
    log:
        "logs/figures/snapshots.log",
    benchmark:
        "benchmarks/figures/snapshots.tsv"
    params:
        lake=input_lake,
        render_n=RENDER_N,
        seed=SEEDS[0],
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report figure --which snapshots --lake {params.lake} --config {input.config} "
        "--n {params.render_n} --seeds {params.seed} --snapshot-n {params.render_n} --out {output.figure} > {log} 2>&1"


rule render:
    input:
        checkpoint=expand(str(RUN.checkpoint(FINAL_UPDATE)), seed=SEEDS[0], allow_missing=True),
        config=ENV_CONFIG,
    output:
        gif=report(f"{FIGURES}/episode_{{arch}}_n{{n}}.gif", caption="../report/episode.rst", category="Animations"),
    log:
        "logs/render/{arch}_n{n}.log",
    benchmark:
        "benchmarks/render/{arch}_n{n}.tsv"
    params:
        eval_seed=EVAL_SEED,
        deterministic=DETERMINISTIC,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "OMP_NUM_THREADS={threads} softarm render --checkpoint {input.checkpoint} --scenario nominal "
        "--seed {params.eval_seed} {params.deterministic} --config {input.config} --out {output.gif} > {log} 2>&1"
