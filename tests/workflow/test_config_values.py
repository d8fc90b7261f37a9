"""Config values as a person writes them, in config.yaml and via --config; cross-field checks before any job."""

import json
import re

import pytest

from tests.workflow.workflow_helpers import assert_refused, checked_config, snakemake

NOTATION = {
    "env": "{physics: {youngs_modulus: 2.0e6, dt: 2.5e-4}, task: {horizon: 1e3}}",
    "train": "{actor_lr: 3e-4, minibatch_size: 4e3}",
    "budgets": "{smoke: {train: {updates: 1e1}}}",
}
RESOLVED = {
    "env": {"physics": {"youngs_modulus": 2.0e6, "dt": 2.5e-4}, "task": {"horizon": 1000}},
    "train": {"actor_lr": 3e-4, "minibatch_size": 4000},
    "updates": 10,
}


def train_config(output: str) -> dict:
    """The config the trainings read (the JSON of the train_config job's command)."""
    match = re.search(r"softarm workflow write-config --mapping '(.*?)' --out results/config/train\.yaml", output)
    assert match, output[-3000:]
    return json.loads(match.group(1))


def check_resolved(output: str) -> None:
    config = train_config(output)
    assert config["env"]["physics"] == RESOLVED["env"]["physics"]
    assert config["env"]["task"] == RESOLVED["env"]["task"] and isinstance(config["env"]["task"]["horizon"], int)
    assert config["train"] == RESOLVED["train"]
    assert config["budgets"]["smoke"]["train"]["updates"] == RESOLVED["updates"]
    assert "/update_00010.pt" in output  # the final evaluations read the checkpoint of update 10


def test_scientific_notation_in_the_config_file(workdir):
    (workdir / "override.yaml").write_text("budget: smoke\n" + "".join(f"{k}: {v}\n" for k, v in NOTATION.items()))
    result = snakemake(workdir, "-n", "-p", "--configfile", "config.yaml", "override.yaml")
    assert result.returncode == 0, result.stdout + result.stderr
    check_resolved(result.stdout + result.stderr)


def test_scientific_notation_via_config_on_the_command_line(workdir):
    result = snakemake(workdir, "-n", "-p", "--config", "budget=smoke", *(f"{k}={v}" for k, v in NOTATION.items()))
    assert result.returncode == 0, result.stdout + result.stderr
    check_resolved(result.stdout + result.stderr)


@pytest.mark.parametrize(
    ("config", "expected"),
    [
        ("env={physics: {dt: 3.0e-4}}", ["physics.dt=0.0003 must divide task.control_dt=0.002"]),
        ("env={failure: {actuator: 5}}", ["env.failure.actuator must be in 0..1", "got 5 (n = 2 is in grid.n)"]),
        ("train={gamma: 1.5e0}", ["train.gamma must be in [0, 1], got 1.5"]),
        ("budgets={smoke: {train: {num_arms: 2.5e1}}}", ["budgets.smoke.train.num_arms must be an integer, got 25.0"]),
        ("env={task: {horizon: 1e3x}}", ["env.task.horizon must be an integer, got '1e3x'"]),
    ],
)
def test_bad_value_via_config_is_refused(config, expected):
    with pytest.raises(ValueError) as err:
        checked_config(config=("budget=smoke", config))
    assert_refused(err.value, expected)


def test_actuator_is_checked_against_every_n_of_the_grid(workdir):
    checked_config(config=("budget=smoke", "grid={n: [8, 4]}", "env={failure: {actuator: 3}}"))
    # softarm's checks in common.smk, end to end: the run stops before any job.
    bad = snakemake(workdir, "-n", "--config", "budget=smoke", "grid={n: [8, 3]}", "env={failure: {actuator: 3}}")
    output = bad.stdout + bad.stderr
    assert bad.returncode != 0 and "env.failure.actuator must be in 0..2 for n_sections=3, got 3" in output
    assert "Job stats" not in output
