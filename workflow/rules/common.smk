# Helpers shared by the rules: the grid, the budget, the paths of one cell.
import json
from itertools import product

from softarm.budgets import resolve_preset
from softarm.config import ARCHS as ALL_ARCHS, BASELINES as ALL_BASELINES, SCENARIOS as ALL_SCENARIOS, to_dict
from softarm.configfile import validate_workflow_config
from softarm.rl.rundir import WORKFLOW_RUNS, RunDir

# The schema checks the structure; softarm checks the env, train and budget values and their
# cross-field rules for every n of the grid, so a bad value stops the run before any job.
validate_workflow_config(config)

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
GRID_FILTER = " ".join(["--n", *map(str, NS), "--seeds", *map(str, SEEDS), "--archs", *ARCHS, *BASELINES])


wildcard_constraints:
    arch="|".join(ALL_ARCHS),
    policy="|".join(ALL_BASELINES),
    n=r"\d+",
    seed=r"\d+",
    scenario="|".join(ALL_SCENARIOS),


def run_dir(wildcards):
    """The run folder of the training (arch, n, seed) of ``wildcards``."""
    return str(RUN).format(arch=wildcards.arch, n=wildcards.n, seed=wildcards.seed)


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
    scenarios = scenarios or SCENARIOS
    paths = [
        f"results/lake/episodes/arch={a}/n={n}/seed={s}/scenario={sc}"
        for a, n, s, sc in product(archs or ARCHS, ns or NS, SEEDS, scenarios)
    ]
    if baselines:
        paths += [
            f"results/lake/episodes/arch={p}/n={n}/seed=0/scenario={sc}"
            for p, n, sc in product(BASELINES, ns or NS, scenarios)
        ]
    return paths


def learner_runs(fmt):
    return [fmt.format(arch=a, n=n, seed=s) for a, n, s in product(ARCHS, NS, SEEDS)]


def all_targets():
    targets = [
        *[f"results/tables/scenario1.{ext}" for ext in ("md", "tex", "csv")],
        *[f"results/tables/training_cost.{ext}" for ext in ("md", "csv")],
        "results/figures/training_cost.png",
        "results/figures/training_curves.png",
        "results/figures/metric_vs_n.png",
        "results/figures/paper_comparison.png",
        "results/figures/snapshots.png",
        "results/tables/seeds.md",
        "results/figures/seeds.png",
        *[f"results/figures/episode_{arch}_n{RENDER_N}.gif" for arch in ARCHS],
        "results/mlflow/evaluations.json",
    ]
    if {"disturbance", "actuator_failure"} & set(SCENARIOS):
        targets += [f"results/tables/scenario2_3.{ext}" for ext in ("md", "tex", "csv")]
    if "disturbance" in SCENARIOS:
        targets.append("results/figures/settling_time.png")
    if len(ARCHS) == 2:
        targets += ["results/tables/mappo_vs_ppo.md", "results/figures/mappo_vs_ppo.png"]
    return targets
