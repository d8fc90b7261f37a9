# Helpers shared by the rules: the grid, the budget, the paths of one cell.
import json
import os
import shlex

from softarm.atomic import symlinks_out
from softarm.budgets import resolve_preset
from softarm.config import (
    ARCH_PAIRS,
    ARCHS as ALL_ARCHS,
    BASELINES as ALL_BASELINES,
    SCENARIOS as ALL_SCENARIOS,
    base_arch,
    to_dict,
)
from softarm.configcheck import validate_workflow_config
from softarm.configfile import load_config
from softarm.layout import OUTPUT_ROOTS, WorkflowDir
from softarm.regeneration import check_sources

# Snakemake reads a config file leniently (a key given twice keeps its last value): each is read
# again, strictly (softarm.configfile.load_config), so that one stops the run naming the file.
for configfile_path in workflow.configfiles:
    load_config(configfile_path)
# The schema checks the structure; softarm checks the env, train and budget values and their
# cross-field rules for every n of the grid, so a bad value stops the run before any job.
validate_workflow_config(config)

# Every output stays in the working directory: through a symbolic link under results/, logs/ or
# benchmarks/ leading out of it (planted in a shared folder), Snakemake would delete the old
# outputs there and the jobs write the new ones there.
ESCAPES = symlinks_out(OUTPUT_ROOTS)
if ESCAPES:
    raise ValueError(f"{ESCAPES[0]} is a symbolic link out of the working directory {os.getcwd()}: outputs stay in it")
# From the lake, every cell is a source: Snakemake would keep a table whose cell is missing (an
# existing output whose input no rule makes), so each source the grid names must be there.
if config["from_lake"]:
    check_sources(config)

BUDGET = config["budget"]
# The preset (softarm.budgets) with the config's overrides: the numbers are written nowhere else.
TRAIN_BUDGET = resolve_preset(config, BUDGET).train
EVAL_BUDGET = resolve_preset(config, BUDGET).evaluate
FINAL_UPDATE = TRAIN_BUDGET.updates
ARCHS = config["grid"]["archs"]
NS = sorted(config["grid"]["n"])
SEEDS = config["grid"]["seeds"]
SCENARIOS = config["grid"]["scenarios"]
BASELINES = config["grid"]["baselines"]
EVAL_SEED = config["evaluation"]["seed"]
DETERMINISTIC = "--deterministic" if config["evaluation"]["deterministic"] else ""
TRACKING_URI = config["tracking"]["uri"]
N_BOOT = config["report"]["n_boot"]
RENDER_N = config["report"]["render_n"] if config["report"]["render_n"] in NS else max(NS)
# Wall-clock minutes a training may take (for cluster executors), from its number of env steps.
TRAIN_RUNTIME = TRAIN_BUDGET.runtime_minutes

# Every path of the workflow directory comes from softarm.layout (its docstring draws the tree);
# the run folder's inside from softarm.rl.rundir.RunDir. Arguments left out stay wildcards.
WF = WorkflowDir()
RUN = WF.run()  # the run folder of a training as a pattern of the wildcards
LAKE = str(WF.lake)  # final-checkpoint and baseline evaluations, training metrics
TABLES = str(WF.tables)
FIGURES = str(WF.figures)
ENV_CONFIG = str(WF.env_config)  # the env section, as the evaluations and the figures read it
EPISODES = str(WF.cell())
STEPS = str(WF.cell(table="steps"))
BASELINE_EPISODES = str(WF.cell(arch="{policy}", seed=0))
BASELINE_STEPS = str(WF.cell(table="steps", arch="{policy}", seed=0))
TRAINING = str(WF.training())
PROVENANCE = str(WF.provenance())
CURVE = str(WF.cell(WF.curves, scenario="nominal"))  # every checkpoint's evaluation: a lake of its own
MEAN_ACTION_EPISODES = str(WF.cell(WF.mean_action))  # every final cell by its mean action
GRID_FILTER = " ".join(["--n", *map(str, NS), "--seeds", *map(str, SEEDS), "--archs", *ARCHS, *BASELINES])
# Every episode its own target (docs/interpretation.md, "The task family"): the workspace analysis.
SAMPLED_TARGETS = (config["env"].get("task") or {}).get("target_mode", "fixed") == "sampled"


wildcard_constraints:
    arch="|".join(ALL_ARCHS),
    policy="|".join(ALL_BASELINES),
    n=r"\d+",
    seed=r"\d+",
    scenario="|".join(ALL_SCENARIOS),
    x="|".join(ALL_ARCHS),
    y="|".join(ALL_ARCHS),


# One software environment for every rule (`--sdm conda` builds it), named once; a rule file's
# relative path is read from workflow/rules/, where every rule file lies. (Snakemake's global
# `conda:` would instead inject it into snakemake's own process, and --lint asks for one per rule.)
SOFTARM_ENV = "../../envs/softarm.yaml"


def job_log(name):
    """The log of a job, ``logs/NAME.log``: ``name`` is its stage and the rule's wildcards."""
    return str(WF.log(name))


def job_benchmark(name):
    """The Snakemake benchmark of a job, ``benchmarks/NAME.tsv`` (named as its log)."""
    return str(WF.benchmark(name))


def report_table(name, caption):
    """``results/tables/NAME`` in the Snakemake report, captioned by workflow/report/CAPTION.rst."""
    return report(str(WF.tables / name), caption=f"../report/{caption}.rst", category="Tables")


def report_figure(name, caption, category="Figures"):
    """``results/figures/NAME`` in the Snakemake report, captioned by workflow/report/CAPTION.rst."""
    return report(str(WF.figures / name), caption=f"../report/{caption}.rst", category=category)


def paper_table_inputs(scenarios):
    """What one of the paper's tables reads: the final and mean-action evaluations in ``scenarios``."""
    return {
        "episodes": final_evals(scenarios),
        "mean_action": mean_action_evals(scenarios),
    }


def paper_table_outputs(name):
    """One of the paper's tables, ``results/tables/NAME.{md,tex,csv}`` (.md and .csv in the report)."""
    return {
        "md": report_table(f"{name}.md", name),
        "tex": str(WF.table(name, "tex")),
        "csv": report_table(f"{name}.csv", name),
    }


def run_dir(wildcards):
    """The run folder of the training (arch, n, seed) of ``wildcards``."""
    return str(RUN).format(arch=wildcards.arch, n=wildcards.n, seed=wildcards.seed)


def train_priority(wildcards):
    """Longest trainings first, so that the largest MAPPO does not start last and set the wall
    time: MAPPO's update grows with n (one actor head per agent, an n-output critic), PPO's
    barely does (`softarm bench workflow`)."""
    return 1 + int(wildcards.n) if base_arch(wildcards.arch) == "mappo" else 1


def train_config_json():
    """What a training reads: a change here reruns every training (params trigger)."""
    return json.dumps(
        {
            "env": config["env"],
            "train": config["train"],
            "budgets": {BUDGET: {"train": to_dict(TRAIN_BUDGET)}},
        },
        sort_keys=True,
    )


def env_config_json():
    """What an evaluation reads: the env only (episode counts are command-line flags)."""
    return json.dumps({"env": config["env"]}, sort_keys=True)


def final_evals(scenarios=None, archs=None, ns=None, baselines=True):
    """Lake partitions (episodes) of the final-checkpoint and baseline evaluations."""
    scenarios, ns = scenarios or SCENARIOS, ns or NS
    paths = expand(EPISODES, arch=archs or ARCHS, n=ns, seed=SEEDS, scenario=scenarios)
    if baselines:
        paths += expand(BASELINE_EPISODES, policy=BASELINES, n=ns, scenario=scenarios)
    return paths


def scripted_evals(scenarios=None):
    """Lake partitions of the scripted controller's evaluations in ``scenarios`` (all: None): the
    reference of the reports that rank learners against it; none where it is not a baseline."""
    if "scripted" not in BASELINES:
        return []
    scenarios = [s for s in SCENARIOS if s in (scenarios or SCENARIOS)]
    return expand(BASELINE_EPISODES, policy="scripted", n=NS, scenario=scenarios)


def mean_action_evals(scenarios):
    """Lake partitions of the mean-action episode of every learned cell in ``scenarios``."""
    return expand(MEAN_ACTION_EPISODES, arch=ARCHS, n=NS, seed=SEEDS, scenario=scenarios)


def learner_runs(pattern):
    """``pattern`` for every training of the grid (arch, n, seed), in that order."""
    return expand(pattern, arch=ARCHS, n=NS, seed=SEEDS)


def lake_root(path):
    """The lake a partition path lies in: what precedes its table folder (episodes, steps, training)."""
    parts = os.path.normpath(path).split(os.sep)  # an absolute path's first part is "": it stays so
    return os.sep.join(parts[: min(parts.index(t) for t in ("episodes", "steps", "training") if t in parts)])


def output_lake(wildcards, output):
    return lake_root(output[0])


def input_lake(wildcards, input):
    return lake_root(input[0])


def output_mean_action(wildcards, output):
    return lake_root(output.mean_action)


def input_mean_action(wildcards, input):
    return lake_root(input.mean_action[0])


def input_curves(wildcards, input):
    return lake_root(input.curves[0])


def output_stem(wildcards, output):
    """The first output without its suffix: the STEM of `softarm report ... --out STEM`."""
    return os.path.splitext(output[0])[0]


NON_NOMINAL = [s for s in SCENARIOS if s != "nominal"]  # the scenarios of Table II
# What the paper tables' command reads (table_scenario1, table_scenario2_3 differ in nothing else).
PAPER_TABLE_PARAMS = {
    "lake": input_lake,
    "mean_action": input_mean_action,
    "stem": output_stem,
    "grid": GRID_FILTER,
    "n_boot": N_BOOT,
}


# A published study (workflow/rules/studies.smk): the files it names, and the base workflow
# directory it is compared with (its path relative to this one).
STUDY = config.get("study") or {}
STUDY_LABEL = STUDY.get("label", "this")
BASE = WorkflowDir(STUDY["compare"]["workdir"]) if STUDY.get("compare") else None
BASE_LABEL = STUDY["compare"]["label"] if BASE else None


def base_cells(pattern, scenarios=("nominal",)):
    """``pattern`` (a path of this directory's layout) in the base directory, for every cell of
    this grid's learners in ``scenarios``: the base's runs of the same (arch, n, seed).
    """
    return expand(
        os.path.join(BASE.root, pattern),
        arch=ARCHS,
        n=NS,
        seed=SEEDS,
        scenario=scenarios,
    )


# The local-observability study (workflow/rules/studies.smk, observability): each setting's
# workflow directory by its label (softarm.report.observability.SETTINGS), "." for this one; a
# label set to null is left out (a reduced run publishes only some settings).
OBSERVABILITY_SETTINGS = {
    label: workdir for label, workdir in (STUDY.get("settings") or {}).items() if workdir is not None
}
OBSERVABILITY = ("observability", "md"), ("observability", "csv")


def setting_cells(label):
    """The final evaluations of setting ``label`` that the study's family of comparisons reads:
    its archs there (softarm.report.observability.setting_archs; in this directory, those of them
    that this grid runs), on this grid's n, seeds and scenarios, in that setting's workflow
    directory."""
    from softarm.report.observability import setting_archs

    try:
        archs = setting_archs(label)
    except ValueError as err:
        raise ValueError(f"study.settings: {err}") from None
    if os.path.normpath(OBSERVABILITY_SETTINGS[label]) == ".":
        wanted, archs = archs, [arch for arch in archs if arch in ARCHS]
        if not archs:
            raise ValueError(f"study.settings: {label} is this directory, whose grid.archs run none of {wanted}")
    pattern = os.path.normpath(os.path.join(OBSERVABILITY_SETTINGS[label], EPISODES))
    return expand(pattern, arch=archs, n=NS, seed=SEEDS, scenario=SCENARIOS)


def setting_inputs(wildcards):
    """The inputs of the observability job: label -> that setting's cells."""
    return {label: setting_cells(label) for label in OBSERVABILITY_SETTINGS}


def setting_arguments(wildcards, input):
    """``--setting LABEL=LAKE`` for each setting, its lake where its cells lie."""
    lakes = {label: lake_root(getattr(input, label)[0]) for label in OBSERVABILITY_SETTINGS}
    return " ".join(f"--setting {shlex.quote(f'{label}={lake}')}" for label, lake in lakes.items())


def study_targets():
    """What ``snakemake study`` makes: ``study.targets``, the comparison with the base, and the
    local-observability study."""
    targets = list(STUDY.get("targets", []))
    if config["from_lake"]:  # the log-std reads the checkpoints, which a published folder lacks
        targets = [t for t in targets if t != str(WF.table("log_std"))]
    if BASE:
        targets += [
            str(WF.table(f"vs_{BASE_LABEL}")),
            str(WF.table(f"{BASE_LABEL}_aggregate")),
        ]
        targets.append(str(WF.table(f"{BASE_LABEL}_sample_efficiency")))
    if OBSERVABILITY_SETTINGS:
        targets += [str(WF.table(name, ext)) for name, ext in OBSERVABILITY]
        targets.append(str(WF.figure("observability")))
    return targets


def all_targets():
    targets = [
        *expand(f"{TABLES}/scenario1.{{ext}}", ext=("md", "tex", "csv")),
        *expand(f"{TABLES}/training_cost.{{ext}}", ext=("md", "csv")),
        *expand(
            f"{FIGURES}/{{name}}.png",
            name=(
                "training_cost",
                "training_curves",
                "metric_vs_n",
                "paper_comparison",
            ),
        ),
        f"{TABLES}/seeds.md",
        f"{FIGURES}/seeds.png",
        f"{TABLES}/aggregate.md",
        f"{FIGURES}/performance_profiles.png",
        f"{TABLES}/sample_efficiency.md",
        f"{FIGURES}/sample_efficiency.png",
    ]
    if not config["from_lake"]:  # these need the per-step lake, the checkpoints, the MLflow store
        targets += [
            f"{FIGURES}/snapshots.png",
            *expand(f"{FIGURES}/episode_{{arch}}_n{RENDER_N}.gif", arch=ARCHS),
            str(WF.mlflow_evaluations),
        ]
    if {"disturbance", "actuator_failure"} & set(SCENARIOS):
        targets += expand(f"{TABLES}/scenario2_3.{{ext}}", ext=("md", "tex", "csv"))
    if "disturbance" in SCENARIOS:
        targets.append(f"{FIGURES}/settling_time.png")
    if SAMPLED_TARGETS:
        targets += [
            str(WF.table("workspace")),
            str(WF.table("workspace", "csv")),
            str(WF.figure("workspace_success")),
            str(WF.figure("workspace_distance")),
        ]
    for x, y in ARCH_PAIRS:
        if {x, y} <= set(ARCHS):
            targets += [f"{TABLES}/{x}_vs_{y}.md", f"{FIGURES}/{x}_vs_{y}.png"]
    return targets
