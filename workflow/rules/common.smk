# Helpers shared by the rules: the grid, the budget, the paths of one cell.
import json
import os

from softarm.atomic import symlinks_out
from softarm.budgets import resolve_preset
from softarm.config import ARCH_PAIRS, ARCHS as ALL_ARCHS, BASELINES as ALL_BASELINES, SCENARIOS as ALL_SCENARIOS, to_dict
from softarm.configfile import load_config, validate_workflow_config
from softarm.rl.rundir import WORKFLOW_RUNS, RunDir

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
ESCAPES = symlinks_out(("results", "logs", "benchmarks"))
if ESCAPES:
    raise ValueError(f"{ESCAPES[0]} is a symbolic link out of the working directory {os.getcwd()}: outputs stay in it")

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

# The run folder of a training as a pattern of the wildcards; RunDir knows what is inside.
RUN = RunDir(WORKFLOW_RUNS)
CELL = "arch={arch}/n={n}/seed={seed}/scenario={scenario}"
BASELINE_CELL = "arch={policy}/n={n}/seed=0/scenario={scenario}"
# Roots of the outputs; every path below, and the rules' paths, are built from them.
LAKE = "results/lake"  # final-checkpoint and baseline evaluations, training metrics
CURVES = "results/curves"  # every checkpoint's evaluation, for the learning curves: a lake of its own
MEAN_ACTION = "results/mean_action"  # one mean-action episode per final cell: a lake of its own
TABLES = "results/tables"
FIGURES = "results/figures"
ENV_CONFIG = "results/config/env.yaml"  # the env section, as the evaluations and the figures read it
EPISODES = f"{LAKE}/episodes/{CELL}"
STEPS = f"{LAKE}/steps/{CELL}"
BASELINE_EPISODES = f"{LAKE}/episodes/{BASELINE_CELL}"
BASELINE_STEPS = f"{LAKE}/steps/{BASELINE_CELL}"
TRAINING = f"{LAKE}/training/arch={{arch}}/n={{n}}/seed={{seed}}"
CURVE = f"{CURVES}/episodes/arch={{arch}}/n={{n}}/seed={{seed}}/scenario=nominal"
MEAN_ACTION_EPISODES = f"{MEAN_ACTION}/episodes/{CELL}"
GRID_FILTER = " ".join(["--n", *map(str, NS), "--seeds", *map(str, SEEDS), "--archs", *ARCHS, *BASELINES])


wildcard_constraints:
    arch="|".join(ALL_ARCHS),
    policy="|".join(ALL_BASELINES),
    n=r"\d+",
    seed=r"\d+",
    scenario="|".join(ALL_SCENARIOS),
    x="|".join(ALL_ARCHS),
    y="|".join(ALL_ARCHS),


def run_dir(wildcards):
    """The run folder of the training (arch, n, seed) of ``wildcards``."""
    return str(RUN).format(arch=wildcards.arch, n=wildcards.n, seed=wildcards.seed)


def train_priority(wildcards):
    """Longest trainings first, so that the largest MAPPO does not start last and set the wall
    time: MAPPO's update grows with n (one actor head per agent, an n-output critic), PPO's
    barely does (`softarm bench workflow`)."""
    return 1 + int(wildcards.n) if wildcards.arch == "mappo" else 1


def train_config_json():
    """What a training reads: a change here reruns every training (params trigger)."""
    return json.dumps(
        {"env": config["env"], "train": config["train"], "budgets": {BUDGET: {"train": to_dict(TRAIN_BUDGET)}}},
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


def mean_action_evals(scenarios):
    """Lake partitions of the mean-action episode of every learned cell in ``scenarios``."""
    return expand(MEAN_ACTION_EPISODES, arch=ARCHS, n=NS, seed=SEEDS, scenario=scenarios)


def learner_runs(pattern):
    """``pattern`` for every training of the grid (arch, n, seed), in that order."""
    return expand(pattern, arch=ARCHS, n=NS, seed=SEEDS)


def lake_root(path):
    """The lake a partition path lies in: what precedes its table folder (episodes, steps, training)."""
    parts = os.path.normpath(path).split(os.sep)
    return os.path.join(*parts[: min(parts.index(t) for t in ("episodes", "steps", "training") if t in parts)])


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


def all_targets():
    targets = [
        *expand(f"{TABLES}/scenario1.{{ext}}", ext=("md", "tex", "csv")),
        *expand(f"{TABLES}/training_cost.{{ext}}", ext=("md", "csv")),
        *expand(f"{FIGURES}/{{name}}.png", name=("training_cost", "training_curves", "metric_vs_n", "paper_comparison")),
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
            "results/mlflow/evaluations.json",
        ]
    if {"disturbance", "actuator_failure"} & set(SCENARIOS):
        targets += expand(f"{TABLES}/scenario2_3.{{ext}}", ext=("md", "tex", "csv"))
    if "disturbance" in SCENARIOS:
        targets.append(f"{FIGURES}/settling_time.png")
    for x, y in ARCH_PAIRS:
        if {x, y} <= set(ARCHS):
            targets += [f"{TABLES}/{x}_vs_{y}.md", f"{FIGURES}/{x}_vs_{y}.png"]
    return targets
