# Helpers shared by the rules: the grid, the budget, the paths of one cell.
import json
from itertools import product

from softarm.configfile import validate_workflow_config
from softarm.rl.rundir import WORKFLOW_RUNS, RunDir

# The schema checks the structure; softarm checks the env, train and budget values and their
# cross-field rules for every n of the grid, so a bad value stops the run before any job.
validate_workflow_config(config)

BUDGET = config["budget"]
TRAIN_BUDGET = config["budgets"][BUDGET]["train"]
EVAL_BUDGET = config["budgets"][BUDGET]["evaluate"]
FINAL_UPDATE = TRAIN_BUDGET["updates"]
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
# Wall-clock minutes a training may take per budget (for cluster executors).
TRAIN_RUNTIME = {"smoke": 15, "default": 120, "paper": 4320}[BUDGET]

# The run folder of a training as a pattern of the wildcards; RunDir knows what is inside.
RUN = RunDir(WORKFLOW_RUNS)
CELL = "arch={arch}/n={n}/seed={seed}/scenario={scenario}"
BASELINE_CELL = "arch={policy}/n={n}/seed=0/scenario={scenario}"
GRID_FILTER = " ".join(["--n", *map(str, NS), "--seeds", *map(str, SEEDS), "--archs", *ARCHS, *BASELINES])


wildcard_constraints:
    arch="ppo|mappo",
    policy="random|scripted",
    n=r"\d+",
    seed=r"\d+",
    scenario="nominal|disturbance|actuator_failure",


def train_config_json():
    """What a training reads: a change here reruns every training (params trigger)."""
    return json.dumps(
        {"env": config["env"], "train": config["train"], "budgets": {BUDGET: {"train": TRAIN_BUDGET}}},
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
