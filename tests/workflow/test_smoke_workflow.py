"""The smoke workflow end to end, then partial rebuilds as dry runs on its results."""

import copy
import shutil
import sqlite3
import subprocess
import time

import polars as pl
import pytest

from tests.workflow.workflow_helpers import BIN, copy_workflow, job_counts, snakemake

# The full smoke grid, as `snakemake --cores 2 --config budget=smoke` runs it (under 4 minutes here).
GRID_N = [2, 3, 4, 6, 8, 12]
CELLS = 2 * len(GRID_N)  # (arch, n) trainings
BASE = {
    "budget": "smoke",
    "grid": {
        "archs": ["ppo", "mappo"],
        "n": GRID_N,
        "seeds": [0],
        "scenarios": ["nominal", "disturbance", "actuator_failure"],
        "baselines": ["random", "scripted"],
    },
}
SETUP = {"mlflow_init", "train_config", "env_config"}
# Minutes alone here; the bound leaves room for a machine shared with other work.
pytestmark = pytest.mark.timeout(2400)


def merged(**changes):
    config = copy.deepcopy(BASE)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(config.get(key), dict):
            config[key].update(value)
        else:
            config[key] = value
    return config


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    workdir = copy_workflow(tmp_path_factory.mktemp("smoke"))
    start = time.monotonic()
    result = snakemake(workdir, "--cores", "2", overrides=BASE, timeout=2100)
    elapsed = time.monotonic() - start
    assert result.returncode == 0, result.stderr[-5000:]
    print(f"smoke workflow (full grid) wall time: {elapsed:.0f} s")
    return workdir


def dry(workdir, *targets, **changes):
    result = snakemake(workdir, "-n", *targets, overrides=merged(**changes))
    assert result.returncode == 0, result.stderr[-3000:]
    return job_counts(result.stdout + result.stderr)


def test_outputs(smoke):
    for name in ("scenario1", "scenario2_3"):
        for ext in ("md", "tex", "csv"):
            assert (smoke / "results/tables" / f"{name}.{ext}").stat().st_size > 0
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
        assert (smoke / "results/figures" / f"{name}.png").stat().st_size > 10_000
    for arch in ("ppo", "mappo"):
        assert (smoke / f"results/figures/episode_{arch}_n8.gif").stat().st_size > 0
    md = (smoke / "results/tables/scenario1.md").read_text()
    assert "| Success Rate (%) | Distributed |" in md
    cost = (smoke / "results/tables/training_cost.md").read_text()
    assert all(f"mappo | {n} |" in cost and f"ppo | {n} |" in cost for n in GRID_N)
    seeds = pl.read_csv(smoke / "results/tables/seeds.csv")
    assert seeds.height == len(GRID_N) * 2 * 3 and set(seeds["seed"]) == {0}  # (n, arch, scenario), one seed


def test_mlflow_has_training_and_nested_evaluation_runs(smoke):
    with sqlite3.connect(smoke / "mlflow.db") as db:
        experiments = db.execute("SELECT name FROM experiments").fetchall()
        runs = db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        nested = db.execute("SELECT COUNT(*) FROM tags WHERE key = 'mlflow.parentRunId'").fetchone()[0]
    assert ("softarm",) in experiments
    assert runs >= CELLS + CELLS * 3 and nested >= CELLS * 3


def test_nothing_to_do_after_a_run(smoke):
    assert dry(smoke) == {}


def test_deleted_figure_rebuilds_alone(smoke):
    (smoke / "results/figures/settling_time.png").unlink()
    assert dry(smoke, "results/figures/settling_time.png") == {"figure_settling_time": 1}
    result = snakemake(smoke, "--cores", "1", "results/figures/settling_time.png", overrides=BASE)
    assert result.returncode == 0 and (smoke / "results/figures/settling_time.png").is_file()


def test_adding_an_n_runs_only_its_jobs(smoke):
    counts = dry(smoke, grid={"n": [*GRID_N, 5]})
    assert counts["train"] == 2 and counts["evaluate"] == 6 and counts["evaluate_baseline"] == 6
    assert counts["evaluate_curve"] == 2 and counts["ingest_training"] == 2
    assert not SETUP & set(counts)


def test_adding_a_seed_runs_only_its_trainings(smoke):
    counts = dry(smoke, grid={"seeds": [0, 1]})
    assert counts["train"] == CELLS and counts["evaluate"] == 3 * CELLS and "evaluate_baseline" not in counts
    assert "render" not in counts


def test_hyperparameter_change_reruns_trainings_not_baselines(smoke):
    counts = dry(smoke, train={"ent_coef": 0.02})
    assert counts["train_config"] == 1 and counts["train"] == CELLS and counts["evaluate"] == 3 * CELLS
    assert "evaluate_baseline" not in counts and "env_config" not in counts and "mlflow_init" not in counts


def _evaluate_budget(smoke, **changes):
    """A dry run with the smoke preset's evaluation fields ``changes`` overridden."""
    return dry(smoke, budgets={"smoke": {"evaluate": changes}})


def test_evaluation_budget_change_reruns_learned_evaluations_only(smoke):
    counts = _evaluate_budget(smoke, episodes=20)
    assert "train" not in counts and counts["evaluate"] == 3 * CELLS and "evaluate_baseline" not in counts
    assert "evaluate_curve" not in counts


def test_baseline_budget_change_reruns_baselines_only(smoke):
    counts = _evaluate_budget(smoke, baseline_episodes=20)
    assert counts["evaluate_baseline"] == 3 * CELLS
    assert not {"train", "evaluate", "evaluate_curve"} & set(counts)


def test_report_is_self_contained(smoke):
    result = snakemake(smoke, "--report", "report.html", overrides=BASE)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (smoke / "report.html").stat().st_size > 100_000


def test_tables_and_figures_are_remade_from_a_published_folder(smoke, tmp_path):
    published = tmp_path / "published"
    result = subprocess.run(
        [str(BIN / "softarm"), "workflow", "publish", "--from", str(smoke), "--out", str(published)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert not list(published.glob("results/runs/*/*/*/checkpoints")) and not (published / "mlflow.db").exists()
    tables = {p.name: p.read_bytes() for p in (published / "results/tables").iterdir()}
    shutil.rmtree(published / "results/tables")
    shutil.rmtree(published / "results/figures")

    result = snakemake(smoke, "--cores", "2", "--directory", str(published), overrides=merged(from_lake=True))
    assert result.returncode == 0, result.stderr[-3000:]
    jobs = job_counts(result.stdout + result.stderr)
    assert jobs["table_scenario1"] == 1 and not {"train", "evaluate", "evaluate_curve", "render"} & set(jobs)
    assert {p.name: p.read_bytes() for p in (published / "results/tables").iterdir()} == tables
    for name in ("training_curves", "metric_vs_n", "paper_comparison", "settling_time", "training_cost", "seeds"):
        assert (published / "results/figures" / f"{name}.png").stat().st_size > 10_000
