# Aggregation of the lake into the tables. Each rule's inputs are exactly the partitions it
# reads, so building one table evaluates only the scenarios it shows.


rule table_scenario1:
    input:
        episodes=final_evals(["nominal"]),
    output:
        md=report("results/tables/scenario1.md", caption="../report/scenario1.rst", category="Tables"),
        tex="results/tables/scenario1.tex",
        csv=report("results/tables/scenario1.csv", caption="../report/scenario1.rst", category="Tables"),
    log:
        "logs/tables/scenario1.log",
    benchmark:
        "benchmarks/tables/scenario1.tsv"
    params:
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report table --which scenario1 --lake results/lake --out results/tables/scenario1 "
        "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule table_scenario2_3:
    input:
        episodes=final_evals([s for s in SCENARIOS if s != "nominal"]),
    output:
        md=report("results/tables/scenario2_3.md", caption="../report/scenario2_3.rst", category="Tables"),
        tex="results/tables/scenario2_3.tex",
        csv=report("results/tables/scenario2_3.csv", caption="../report/scenario2_3.rst", category="Tables"),
    log:
        "logs/tables/scenario2_3.log",
    benchmark:
        "benchmarks/tables/scenario2_3.tsv"
    params:
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report table --which scenario2_3 --lake results/lake --out results/tables/scenario2_3 "
        "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule mappo_vs_ppo:
    input:
        episodes=final_evals(baselines=False),
    output:
        md=report("results/tables/mappo_vs_ppo.md", caption="../report/mappo_vs_ppo.rst", category="Tables"),
        csv="results/tables/mappo_vs_ppo.csv",
        crossover="results/tables/mappo_vs_ppo.json",
        figure=report("results/figures/mappo_vs_ppo.png", caption="../report/mappo_vs_ppo.rst", category="Figures"),
    log:
        "logs/tables/mappo_vs_ppo.log",
    benchmark:
        "benchmarks/tables/mappo_vs_ppo.tsv"
    params:
        grid=GRID_FILTER,
        n_boot=N_BOOT,
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report improvement --lake results/lake --out results/tables/mappo_vs_ppo "
        "--figure {output.figure} {params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule per_seed:
    input:
        episodes=final_evals(baselines=False),
    output:
        md=report("results/tables/seeds.md", caption="../report/seeds.rst", category="Tables"),
        csv="results/tables/seeds.csv",
        figure=report("results/figures/seeds.png", caption="../report/seeds.rst", category="Figures"),
    log:
        "logs/tables/seeds.log",
    benchmark:
        "benchmarks/tables/seeds.tsv"
    params:
        grid=GRID_FILTER,
        stem=lambda wildcards, output: output.md.removesuffix(".md"),
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/softarm.yaml"
    shell:
        "softarm report seeds --lake results/lake --out {params.stem} --figure {output.figure} {params.grid} > {log} 2>&1"


rule training_cost:
    input:
        summaries=learner_runs(str(RUN.summary)),
    output:
        md=report("results/tables/training_cost.md", caption="../report/training_cost.rst", category="Tables"),
        csv="results/tables/training_cost.csv",
        figure=report("results/figures/training_cost.png", caption="../report/training_cost.rst", category="Figures"),
    log:
        "logs/tables/training_cost.log",
    benchmark:
        "benchmarks/tables/training_cost.tsv"
    params:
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
        "--out results/tables/training_cost --figure {output.figure} > {log} 2>&1"
