# A published study's own outputs (docs/results/README.md lists the studies): `snakemake study`
# makes the files that config `study.targets` names, with `study.compare` the comparison of this
# directory's runs with a base workflow directory's same cells, and with `study.settings` the
# local-observability study over several directories' lakes, all into this directory
# (results/tables, results/figures). None of them is in `rule all`: a study is asked for by name.


# The comparison with a base directory: only where the study names one.
if BASE:

    rule compare_base:
        # This directory's final nominal evaluations (and curves) against the base's of the same
        # (arch, n, seed): P(this better) per cell, with a verdict, and P(this reaches 90 % sooner).
        input:
            episodes=final_evals(["nominal"], baselines=False),
            curves=learner_runs(CURVE),
            base=base_cells(EPISODES),
            base_curves=base_cells(CURVE),
        output:
            md=str(WF.table(f"vs_{BASE_LABEL}")),
            csv=str(WF.table(f"vs_{BASE_LABEL}", "csv")),
            figure=str(WF.figure(f"vs_{BASE_LABEL}")),
        log:
            job_log(f"studies/vs_{BASE_LABEL}"),
        benchmark:
            job_benchmark(f"studies/vs_{BASE_LABEL}")
        localrule: True
        conda:
            SOFTARM_ENV
        resources:
            mem_mb=4000,
            runtime=30,
        params:
            base=lambda wildcards, input: f"{BASE_LABEL}={lake_root(input.base[0])}",
            other=lambda wildcards, input: f"{STUDY_LABEL}={lake_root(input.episodes[0])}",
            base_curves=lambda wildcards, input: lake_root(input.base_curves[0]),
            curves=input_curves,
            stem=output_stem,
            note=STUDY["compare"].get("note", ""),
            factor=STUDY["compare"].get("factor", "config_hash"),
            n_boot=N_BOOT,
        shell:
            "softarm report compare --base {params.base:q} --other {params.other:q} "
            "--curves {params.base_curves:q} {params.curves} --out {params.stem} --figure {output.figure} "
            "--note {params.note:q} --factor {params.factor} --n-boot {params.n_boot} > {log} 2>&1"

    rule base_aggregate:
        # The rliable aggregates of the base's same cells: MAPPO vs PPO there, beside this
        # directory's own (rule aggregate).
        input:
            episodes=base_cells(EPISODES, scenarios=ALL_SCENARIOS),
        output:
            md=str(WF.table(f"{BASE_LABEL}_aggregate")),
            csv=str(WF.table(f"{BASE_LABEL}_aggregate", "csv")),
            improvement=str(WF.table(f"{BASE_LABEL}_aggregate_improvement", "csv")),
            figure=str(WF.figure(f"{BASE_LABEL}_profiles")),
        log:
            job_log(f"studies/{BASE_LABEL}_aggregate"),
        benchmark:
            job_benchmark(f"studies/{BASE_LABEL}_aggregate")
        localrule: True
        conda:
            SOFTARM_ENV
        resources:
            mem_mb=2000,
            runtime=30,
        params:
            lake=input_lake,
            stem=output_stem,
            grid=GRID_FILTER,
            n_boot=N_BOOT,
        shell:
            "softarm report aggregate --lake {params.lake:q} --out {params.stem} --figure {output.figure} "
            "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"

    rule base_sample_efficiency:
        # The base's same cells' checkpoints against their env steps, beside this directory's own.
        input:
            training=base_cells(TRAINING),
            curves=base_cells(CURVE),
        output:
            md=str(WF.table(f"{BASE_LABEL}_sample_efficiency")),
            csv=str(WF.table(f"{BASE_LABEL}_sample_efficiency", "csv")),
            figure=str(WF.figure(f"{BASE_LABEL}_sample_efficiency")),
        log:
            job_log(f"studies/{BASE_LABEL}_sample_efficiency"),
        benchmark:
            job_benchmark(f"studies/{BASE_LABEL}_sample_efficiency")
        localrule: True
        conda:
            SOFTARM_ENV
        resources:
            mem_mb=2000,
            runtime=30,
        params:
            lake=lambda wildcards, input: lake_root(input.training[0]),
            curves=input_curves,
            stem=output_stem,
            grid=GRID_FILTER,
            n_boot=N_BOOT,
        shell:
            "softarm report sample-efficiency --lake {params.lake:q} --curves {params.curves:q} --out {params.stem} "
            "--figure {output.figure} {params.grid} --n-boot {params.n_boot} > {log} 2>&1"


# The local-observability study: only where the study names its settings' directories.
if OBSERVABILITY_SETTINGS:

    rule observability:
        # Each setting's final evaluations (study.settings: label -> workflow directory) compared
        # over training runs by the declared family: per n the difference in units and P(X better),
        # per comparison and metric a permutation test stratified by n, Holm over the family.
        input:
            unpack(setting_inputs),
        output:
            md=str(WF.table("observability")),
            csv=str(WF.table("observability", "csv")),
            figure=str(WF.figure("observability")),
        log:
            job_log("studies/observability"),
        benchmark:
            job_benchmark("studies/observability")
        localrule: True
        conda:
            SOFTARM_ENV
        resources:
            mem_mb=4000,
            runtime=30,
        params:
            settings=setting_arguments,
            stem=output_stem,
            grid=" ".join(["--n", *map(str, NS), "--seeds", *map(str, SEEDS)]),
            n_boot=N_BOOT,
        shell:
            "softarm report observability {params.settings} --out {params.stem} --figure {output.figure} "
            "{params.grid} --n-boot {params.n_boot} > {log} 2>&1"


rule log_std:
    # The log-std of every action dimension at every checkpoint of the grid's trainings: it reads
    # the checkpoints, which a published folder does not keep.
    input:
        final=learner_runs(str(RUN.checkpoint(FINAL_UPDATE))),
    output:
        md=str(WF.table("log_std")),
        csv=str(WF.table("log_std", "csv")),
        figure=str(WF.figure("log_std")),
    log:
        job_log("studies/log_std"),
    benchmark:
        job_benchmark("studies/log_std")
    localrule: True
    conda:
        SOFTARM_ENV
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        runs=learner_runs(str(RUN)),
        stem=output_stem,
    shell:
        "softarm report log-std --runs {params.runs} --out {params.stem} --figure {output.figure} > {log} 2>&1"


rule study:
    input:
        study_targets(),
    localrule: True
