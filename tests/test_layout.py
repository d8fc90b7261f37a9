"""softarm.layout: the workflow directory's paths, as the rules, publish and the commands use them."""

from pathlib import Path

from softarm.lake.schema import CELL_KEYS, TRAINING
from softarm.layout import RUNS, WorkflowDir
from softarm.rl.rundir import RunDir


def test_the_relative_paths_are_the_rules_paths():
    here = WorkflowDir()
    assert str(here.lake) == "results/lake" and str(here.curves) == "results/curves"
    assert str(here.mean_action) == "results/mean_action"
    assert str(here.env_config) == "results/config/env.yaml" and str(here.train_config) == "results/config/train.yaml"
    assert str(here.tracking) == "results/mlflow/experiment.json"
    assert str(here.mlflow_evaluations) == "results/mlflow/evaluations.json"
    assert str(here.table("scenario1", "tex")) == "results/tables/scenario1.tex"
    assert str(here.figure("episode_ppo_n8", "gif")) == "results/figures/episode_ppo_n8.gif"
    assert str(here.log("tables/seeds")) == "logs/tables/seeds.log"
    assert str(here.train_benchmark()) == "benchmarks/train/{arch}_n{n}_seed{seed}.tsv"
    assert str(here.manifest) == "manifest.json"


def test_defaults_stay_wildcards_and_values_fill_them():
    here = WorkflowDir()
    assert str(here.cell()) == "results/lake/episodes/arch={arch}/n={n}/seed={seed}/scenario={scenario}"
    assert str(here.cell(here.curves, "episodes", "ppo", 4, 0, "nominal")) == (
        "results/curves/episodes/arch=ppo/n=4/seed=0/scenario=nominal"
    )
    assert str(here.training("mappo", 2, 1)) == "results/lake/training/arch=mappo/n=2/seed=1"
    assert isinstance(here.run(), RunDir) and str(here.run()) == RUNS
    assert str(WorkflowDir("pub").run("ppo", 8, 2).summary) == "pub/results/runs/ppo/n8/seed2/train_summary.json"


def test_the_partitions_are_the_lakes_keys_and_the_runs_rundirs():
    cell = Path(str(WorkflowDir().cell()))
    assert [part.split("=")[0] for part in cell.parts[3:]] == list(CELL_KEYS[:4])  # the job's partition
    training = Path(str(WorkflowDir().training()))
    assert [part.split("=")[0] for part in training.parts[3:]] == list(TRAINING.partition_keys)
