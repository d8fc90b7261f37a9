"""Partial rebuilds on a fresh checkout (dry runs): a target builds only what it needs."""

import re

import pytest

from softarm.config import ARCH_PAIRS
from tests.workflow.workflow_helpers import copy_workflow, job_counts, snakemake

SETUP = {"mlflow_init": 1, "train_config": 1, "env_config": 1}


@pytest.fixture(scope="module")
def dry(tmp_path_factory):
    """The log of a smoke dry run of some targets on a fresh checkout: one snakemake start per set
    of targets for the whole module, since tests asking the same targets read the same DAG."""
    workdir = copy_workflow(tmp_path_factory.mktemp("dag"))
    logs = {}

    def log(*targets):
        if targets not in logs:
            result = snakemake(workdir, "-n", *targets, "--config", "budget=smoke")
            assert result.returncode == 0, result.stderr[-3000:]
            logs[targets] = result.stdout + result.stderr
        return logs[targets]

    return log


def test_one_cell_trains_and_evaluates_only_that_cell(dry):
    counts = job_counts(dry("results/lake/episodes/arch=ppo/n=4/seed=0/scenario=disturbance"))
    assert counts == {**SETUP, "train": 1, "evaluate": 1}


def test_table_one_evaluates_only_the_nominal_scenario(dry):
    counts = job_counts(dry("results/tables/scenario1.md"))
    assert counts == {
        **SETUP,
        "train": 12,
        "evaluate": 12,
        "evaluate_baseline": 12,
        "table_scenario1": 1,
    }


def test_settling_time_figure_needs_only_the_disturbance_scenario(dry):
    counts = job_counts(dry("results/figures/settling_time.png"))
    assert counts == {**SETUP, "train": 12, "evaluate": 12, "evaluate_baseline": 12, "figure_settling_time": 1}


def test_training_curves_need_no_learner_evaluation_but_the_scripted_reference(dry):
    counts = job_counts(dry("results/figures/training_curves.png"))
    assert counts == {
        "mlflow_init": 1,
        "train_config": 1,
        "env_config": 1,
        "train": 12,
        "evaluate_curve": 12,
        "ingest_training": 12,
        "evaluate_baseline": 6,  # scripted, nominal, one per n: the success row's reference
        "figure_training_curves": 1,
    }


def test_reports_ranked_against_the_scripted_controller_wait_for_its_evaluations(dry):
    # They read its episodes from the lake: without the dependency they could run before its
    # evaluations land, or between them, and then fail or depend on the job order.
    for target, rule in (("results/tables/aggregate.md", "aggregate"), ("results/tables/seeds.md", "per_seed")):
        counts = job_counts(dry(target))
        assert counts == {**SETUP, "train": 12, "evaluate": 36, "evaluate_baseline": 18, rule: 1}, target


def test_full_workflow_dag(dry):
    counts = job_counts(dry())
    assert counts["train"] == 12 and counts["evaluate"] == 36 and counts["evaluate_baseline"] == 36
    assert counts["evaluate_curve"] == 12 and counts["render"] == 2
    assert counts["aggregate"] == counts["sample_efficiency"] == 1


def test_three_seed_override_triples_the_learner_jobs_only(workdir):
    result = snakemake(workdir, "-n", "--configfile", "config.yaml", "workflow/overrides/three_seeds.yaml")
    assert result.returncode == 0, result.stderr[-3000:]
    counts = job_counts(result.stdout + result.stderr)
    assert counts["train"] == 36 and counts["evaluate"] == 108 and counts["evaluate_baseline"] == 36


def test_paper_budget_evaluates_baselines_with_their_own_episode_count(workdir):
    cells = [f"results/lake/episodes/arch={arch}/n=2/seed=0/scenario=nominal" for arch in ("ppo", "random")]
    result = snakemake(workdir, "-n", "-p", *cells, "--config", "budget=paper")
    assert result.returncode == 0, result.stderr[-3000:]
    commands = [line for line in (result.stdout + result.stderr).splitlines() if "softarm evaluate " in line]
    learned = [c for c in commands if "--checkpoint" in c]
    baseline = [c for c in commands if "--policy random" in c]
    assert len(learned) == 1 and " --episodes 10000 " in learned[0]
    assert len(baseline) == 1 and " --episodes 1000 " in baseline[0]


def test_trainings_start_longest_first(dry):
    log = dry("results/tables/scenario1.md")  # the DAG of table 1's test
    jobs = re.findall(r"rule train:.*?arch=(\w+), n=(\d+), seed=0\s+priority: (\d+)", log, re.S)
    found = {(arch, int(n)): int(p) for arch, n, p in jobs}
    assert len(found) == 12, found
    mappo = [found["mappo", n] for n in (12, 8, 6, 4, 3, 2)]
    assert mappo == sorted(mappo, reverse=True) and len(set(mappo)) == 6
    assert min(mappo) > max(found["ppo", n] for n in (2, 3, 4, 6, 8, 12))


def test_ablation_override_adds_the_two_ablations_as_archs(workdir):
    result = snakemake(workdir, "-n", "--configfile", "config.yaml", "workflow/overrides/ablation.yaml")
    assert result.returncode == 0, result.stderr[-3000:]
    counts = job_counts(result.stdout + result.stderr)
    trainings = 4 * 4 * 5  # (arch, n, seed)
    assert counts["train"] == trainings and counts["evaluate"] == 3 * trainings
    assert counts["evaluate_curve"] == trainings and counts["evaluate_baseline"] == 2 * 4 * 3
    pairs = [(x, y) for x, y in ARCH_PAIRS if {x, y} <= {"ppo", "mappo", "ippo", "mappo_nomsg"}]
    assert counts["improvement"] == len(pairs) == 5 and counts["render"] == 4
    for arch in ("ippo", "mappo_nomsg"):
        assert f"results/runs/{arch}/n12/seed4/checkpoints/update_00300.pt" in result.stdout + result.stderr
    for x, y in pairs:
        assert f"results/tables/{x}_vs_{y}.md" in result.stdout + result.stderr


def test_reward_override_runs_the_two_by_two_in_one_directory(workdir):
    result = snakemake(workdir, "-n", "--configfile", "config.yaml", "workflow/overrides/reward.yaml")
    assert result.returncode == 0, result.stderr[-3000:]
    log = result.stdout + result.stderr
    counts = job_counts(log)
    trainings = 4 * 3 * 5  # (arch, n, seed)
    assert counts["train"] == trainings and counts["evaluate"] == 3 * trainings
    assert counts["evaluate_baseline"] == 2 * 3 * 3 and counts["render"] == 4
    archs = {"ppo", "ppo_shaped", "mappo", "mappo_team"}
    pairs = [(x, y) for x, y in ARCH_PAIRS if {x, y} <= archs]
    assert counts["improvement"] == len(pairs) == 5 and {x for pair in pairs for x in pair} == archs
    for x, y in pairs:
        assert f"results/tables/{x}_vs_{y}.md" in log
