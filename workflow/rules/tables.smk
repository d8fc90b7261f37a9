# Aggregation of the lake into the tables. Each rule's inputs are exactly the partitions it
# reads, so building one table evaluates only the scenarios it shows. All are local rules: on a
# cluster they run where snakemake runs, seconds of reading not worth a queued job.


rule table_scenario1:
    localrule: True
    input:
        episodes=final_evals(["nominal"]),
        mean_action=mean_action_evals(["nominal"]),
    output:
        md=report(f"{TABLES}/scenario1.md", caption="../report/scenario1.rst", category="Tables"),
        tex=f"{TABLES}/scenario1.tex",
        csv=report(f"{TABLES}/scenario1.csv", caption="../report/scenario1.rst", category="Tables"),
    log:
        "logs/tables/scenario1.log",
    benchmark:
        "benchmarks/tables/scenario1.tsv"
    params:
        lake=input_lake,
        mean_action=input_mean_action,
        stem=output_stem,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report table --which scenario1 --lake {params.lake} --mean-action-lake {params.mean_action} "
        "--out {params.stem} "
        "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule table_scenario2_3:
    localrule: True
    input:
        episodes=final_evals([s for s in SCENARIOS if s != "nominal"]),
        mean_action=mean_action_evals([s for s in SCENARIOS if s != "nominal"]),
    output:
        md=report(f"{TABLES}/scenario2_3.md", caption="../report/scenario2_3.rst", category="Tables"),
        tex=f"{TABLES}/scenario2_3.tex",
        csv=report(f"{TABLES}/scenario2_3.csv", caption="../report/scenario2_3.rst", category="Tables"),
    log:
        "logs/tables/scenario2_3.log",
    benchmark:
        "benchmarks/tables/scenario2_3.tsv"
    params:
        lake=input_lake,
        mean_action=input_mean_action,
        stem=output_stem,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report table --which scenario2_3 --lake {params.lake} --mean-action-lake {params.mean_action} "
        "--out {params.stem} "
        "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule improvement:
    localrule: True
    # P(X beats Y) per (scenario, n) for one pair of ARCH_PAIRS, e.g. mappo_vs_ppo (the paper's).
    input:
        episodes=final_evals(baselines=False),
    output:
        md=report(f"{TABLES}/{{x}}_vs_{{y}}.md", caption="../report/improvement.rst", category="Tables"),
        csv=f"{TABLES}/{{x}}_vs_{{y}}.csv",
        crossover=f"{TABLES}/{{x}}_vs_{{y}}.json",
        figure=report(f"{FIGURES}/{{x}}_vs_{{y}}.png", caption="../report/improvement.rst", category="Figures"),
    log:
        "logs/tables/{x}_vs_{y}.log",
    benchmark:
        "benchmarks/tables/{x}_vs_{y}.tsv"
    params:
        lake=input_lake,
        stem=output_stem,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report improvement --lake {params.lake} --pair {wildcards.x} {wildcards.y} --out {params.stem} "
        "--figure {output.figure} {params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule per_seed:
    localrule: True
    input:
        episodes=final_evals(baselines=False),
    output:
        md=report(f"{TABLES}/seeds.md", caption="../report/seeds.rst", category="Tables"),
        csv=f"{TABLES}/seeds.csv",
        figure=report(f"{FIGURES}/seeds.png", caption="../report/seeds.rst", category="Figures"),
    log:
        "logs/tables/seeds.log",
    benchmark:
        "benchmarks/tables/seeds.tsv"
    params:
        lake=input_lake,
        stem=output_stem,
        grid=GRID_FILTER,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report seeds --lake {params.lake} --out {params.stem} --figure {output.figure} {params.grid} > {log} 2>&1"


rule aggregate:
    localrule: True
    # rliable over training runs (one score per seed and n): IQM, mean, P(X > Y), profiles.
    input:
        episodes=final_evals(baselines=False),
    output:
        md=report(f"{TABLES}/aggregate.md", caption="../report/aggregate.rst", category="Tables"),
        csv=f"{TABLES}/aggregate.csv",
        improvement=f"{TABLES}/aggregate_improvement.csv",
        figure=report(f"{FIGURES}/performance_profiles.png", caption="../report/aggregate.rst", category="Figures"),
    log:
        "logs/tables/aggregate.log",
    benchmark:
        "benchmarks/tables/aggregate.tsv"
    params:
        lake=input_lake,
        stem=output_stem,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report aggregate --lake {params.lake} --out {params.stem} --figure {output.figure} "
        "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule sample_efficiency:
    localrule: True
    # Every evaluated checkpoint against the env steps taken by then (the curves lake).
    input:
        training=learner_runs(TRAINING),
        curves=learner_runs(CURVE),
    output:
        md=report(f"{TABLES}/sample_efficiency.md", caption="../report/sample_efficiency.rst", category="Tables"),
        csv=f"{TABLES}/sample_efficiency.csv",
        figure=report(
            f"{FIGURES}/sample_efficiency.png", caption="../report/sample_efficiency.rst", category="Figures"
        ),
    log:
        "logs/tables/sample_efficiency.log",
    benchmark:
        "benchmarks/tables/sample_efficiency.tsv"
    params:
        lake=input_lake,
        curves=input_curves,
        stem=output_stem,
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report sample-efficiency --lake {params.lake} --curves {params.curves} --out {params.stem} "
        "--figure {output.figure} {params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule training_cost:
    localrule: True
    input:
        summaries=learner_runs(str(RUN.summary)),
    output:
        md=report(f"{TABLES}/training_cost.md", caption="../report/training_cost.rst", category="Tables"),
        csv=f"{TABLES}/training_cost.csv",
        figure=report(f"{FIGURES}/training_cost.png", caption="../report/training_cost.rst", category="Figures"),
    log:
        "logs/tables/training_cost.log",
    benchmark:
        "benchmarks/tables/training_cost.tsv"
    params:
        stem=output_stem,
        # written by the train jobs next to their summaries (benchmark files are not outputs)
        benchmarks=learner_runs("benchmarks/train/{arch}_n{n}_seed{seed}.tsv"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report training-cost --summaries {input.summaries} --benchmarks {params.benchmarks} "
        "--out {params.stem} --figure {output.figure} > {log} 2>&1"
