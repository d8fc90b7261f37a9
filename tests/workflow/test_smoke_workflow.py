"""The suite's shared workflow run (tests/workflow/conftest.py) end to end, then partial
rebuilds as dry runs on its results."""

import copy
import re
import shutil
import sqlite3
import subprocess

import polars as pl
import pytest

from tests.workflow.workflow_helpers import BIN, REPO, SHARED_RUN, job_counts, snakemake

BASE = SHARED_RUN
GRID_N = BASE["grid"]["n"]
CELLS = 2 * len(GRID_N)  # (arch, n) trainings
SETUP = {"mlflow_init", "train_config", "env_config"}
# Minutes alone here; the bound leaves room for a machine shared with other work.
pytestmark = pytest.mark.timeout(2400)


def _merge(config, changes):
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(config.get(key), dict):
            _merge(config[key], value)
        else:
            config[key] = value


def merged(**changes):
    """BASE with ``changes`` merged in at every depth, as Snakemake merges a config file: a change
    of one budget field keeps the run's other budget overrides."""
    config = copy.deepcopy(BASE)
    _merge(config, changes)
    return config


def dry(workdir, *targets, **changes):
    result = snakemake(workdir, "-n", *targets, overrides=merged(**changes))
    assert result.returncode == 0, result.stderr[-3000:]
    return job_counts(result.stdout + result.stderr)


def test_outputs(workflow_run):
    for name in ("scenario1", "scenario2_3"):
        for ext in ("md", "tex", "csv"):
            assert (workflow_run / "results/tables" / f"{name}.{ext}").stat().st_size > 0
    for name in (
        "training_curves",
        "metric_vs_n",
        "paper_comparison",
        "snapshots",
        "settling_time",
        "training_cost",
        "mappo_vs_ppo",
        "seeds",
    ):
        assert (workflow_run / "results/figures" / f"{name}.png").stat().st_size > 10_000
    for arch in ("ppo", "mappo"):
        assert (workflow_run / f"results/figures/episode_{arch}_n8.gif").stat().st_size > 0
    md = (workflow_run / "results/tables/scenario1.md").read_text()
    assert "| Success Rate (%) | Distributed |" in md
    cost = (workflow_run / "results/tables/training_cost.md").read_text()
    assert all(f"mappo | {n} |" in cost and f"ppo | {n} |" in cost for n in GRID_N)
    seeds = pl.read_csv(workflow_run / "results/tables/seeds.csv")
    assert seeds.height == len(GRID_N) * 2 * 3 and set(seeds["seed"]) == {0}  # (n, arch, scenario), one seed


def test_every_rule_outside_the_studies_ran(workflow_run):
    # The shared run is the suite's only real one, so its small grid must still run every rule
    # defined unconditionally outside the studies (the workspace rule needs sampled targets; the
    # studies' rules a study: section, tests/workflow/test_studies.py).
    sources = [REPO / "Snakefile", *sorted((REPO / "workflow/rules").glob("*.smk"))]
    rules = {
        name
        for path in sources
        if path.name != "studies.smk"
        for name in re.findall(r"^rule (\w+):", path.read_text(), re.M)
    }
    [first, *_] = sorted((workflow_run / ".snakemake/log").glob("*.snakemake.log"))  # the fixture's run
    assert set(job_counts(first.read_text())) == rules and len(rules) == 23


def test_mlflow_has_training_and_nested_evaluation_runs(workflow_run):
    with sqlite3.connect(workflow_run / "mlflow.db") as db:
        experiments = db.execute("SELECT name FROM experiments").fetchall()
        runs = db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        nested = db.execute("SELECT COUNT(*) FROM tags WHERE key = 'mlflow.parentRunId'").fetchone()[0]
    assert ("softarm",) in experiments
    assert runs >= CELLS + CELLS * 3 and nested >= CELLS * 3


def test_nothing_to_do_after_a_run(workflow_run):
    assert dry(workflow_run) == {}


def test_deleted_figure_rebuilds_alone(workflow_run):
    (workflow_run / "results/figures/settling_time.png").unlink()
    assert dry(workflow_run, "results/figures/settling_time.png") == {"figure_settling_time": 1}
    result = snakemake(workflow_run, "--cores", "1", "results/figures/settling_time.png", overrides=BASE)
    assert result.returncode == 0 and (workflow_run / "results/figures/settling_time.png").is_file()


def test_adding_an_n_runs_only_its_jobs(workflow_run):
    counts = dry(workflow_run, grid={"n": [*GRID_N, 5]})
    assert counts["train"] == 2 and counts["evaluate"] == 6 and counts["evaluate_baseline"] == 6
    assert counts["evaluate_curve"] == 2 and counts["ingest_training"] == 2
    assert not SETUP & set(counts)


def test_adding_a_seed_runs_only_its_trainings(workflow_run):
    counts = dry(workflow_run, grid={"seeds": [0, 1]})
    assert counts["train"] == CELLS and counts["evaluate"] == 3 * CELLS and "evaluate_baseline" not in counts
    assert "render" not in counts


def test_hyperparameter_change_reruns_trainings_not_baselines(workflow_run):
    counts = dry(workflow_run, train={"ent_coef": 0.02})
    assert counts["train_config"] == 1 and counts["train"] == CELLS and counts["evaluate"] == 3 * CELLS
    assert "evaluate_baseline" not in counts and "env_config" not in counts and "mlflow_init" not in counts


def _evaluate_budget(workflow_run, **changes):
    """A dry run with the workflow_run preset's evaluation fields ``changes`` overridden."""
    return dry(workflow_run, budgets={"smoke": {"evaluate": changes}})


def test_evaluation_budget_change_reruns_learned_evaluations_only(workflow_run):
    counts = _evaluate_budget(workflow_run, episodes=20)
    assert "train" not in counts and counts["evaluate"] == 3 * CELLS and "evaluate_baseline" not in counts
    assert "evaluate_curve" not in counts


def test_baseline_budget_change_reruns_baselines_only(workflow_run):
    counts = _evaluate_budget(workflow_run, baseline_episodes=20)
    assert counts["evaluate_baseline"] == 3 * CELLS
    assert not {"train", "evaluate", "evaluate_curve"} & set(counts)


def test_report_is_self_contained(workflow_run):
    result = snakemake(workflow_run, "--report", "report.html", overrides=BASE)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (workflow_run / "report.html").stat().st_size > 100_000


def test_tables_and_figures_are_remade_from_a_published_folder(workflow_run, tmp_path):
    published = tmp_path / "published"
    result = subprocess.run(
        [str(BIN / "softarm"), "workflow", "publish", "--from", str(workflow_run), "--out", str(published)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert not list(published.glob("results/runs/*/*/*/checkpoints")) and not (published / "mlflow.db").exists()
    tables = {p.name: p.read_bytes() for p in (published / "results/tables").iterdir()}
    shutil.rmtree(published / "results/tables")
    shutil.rmtree(published / "results/figures")

    result = snakemake(workflow_run, "--cores", "2", "--directory", str(published), overrides=merged(from_lake=True))
    assert result.returncode == 0, result.stderr[-3000:]
    jobs = job_counts(result.stdout + result.stderr)
    assert jobs["table_scenario1"] == 1 and not {"train", "evaluate", "evaluate_curve", "render"} & set(jobs)
    assert {p.name: p.read_bytes() for p in (published / "results/tables").iterdir()} == tables
    for name in ("training_curves", "metric_vs_n", "paper_comparison", "settling_time", "training_cost", "seeds"):
        assert (published / "results/figures" / f"{name}.png").stat().st_size > 10_000
