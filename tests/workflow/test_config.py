"""The config is validated, naming the bad key, before any job runs; the workflow lints clean.

The validators the Snakefile and common.smk call decide each case in process (checked_config); one
case per call site goes through snakemake, which must stop before any job.
"""

import time

import pytest
import yaml

from tests.workflow.workflow_helpers import assert_refused, assert_stopped_before_any_job, checked_config, snakemake


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        (
            {"grid": {"archs": ["ppo", "sac"]}},
            ["grid.archs must hold only ppo, mappo, ippo, mappo_nomsg, ppo_shaped, mappo_team; got 'sac'"],
        ),
        ({"grid": {"n": [0]}}, ["0 is less than the minimum of 1", "['grid']['n']"]),
        ({"grid": {"n": [2, 13]}}, ["13 is greater than the maximum of 12", "['grid']['n']"]),
        ({"budgets": {"smoke": {"train": {"updates": -5}}}}, ["['budgets']['smoke']['train']['updates']"]),
        ({"budgets": {"default": {"evaluate": {"episodes": 0}}}}, ["['budgets']['default']['evaluate']['episodes']"]),
        (
            {"budgets": {"paper": {"evaluate": {"baseline_episodes": 0}}}},
            ["['budgets']['paper']['evaluate']['baseline_episodes']"],
        ),
        ({"gird": {"n": [2]}}, ["'gird' was unexpected"]),
        (
            {"grid": {"scenarios": ["nominal", "wind"]}},
            ["grid.scenarios must hold only nominal, disturbance, actuator_failure; got 'wind'"],
        ),
        ({"grid": {"baselines": ["oracle"]}}, ["grid.baselines must hold only random, scripted; got 'oracle'"]),
        ({"grid": {"seeds": "zero"}}, ["'zero' is not of type 'array'", "['grid']['seeds']"]),
        ({"budget": "huge"}, ["budget must be one of smoke, default, paper; got 'huge'"]),
        (
            {"budgets": {"huge": {"train": {"updates": 5}}}},
            ["budgets.huge is not a budget preset (one of smoke, default, paper)"],
        ),
        ({"budgets": {"smoke": {"evaluat": {}}}}, ["'evaluat' was unexpected", "['budgets']['smoke']"]),
        ({"train": {"ent_coef": -1}}, ["train.ent_coef"]),
        ({"train": {"entcoef": 0.1}}, ["unknown key train.entcoef"]),
        ({"env": {"task": {"horizon": 0}}}, ["task.horizon"]),
    ],
)
def test_bad_config_is_refused_naming_the_key(tmp_path, override, expected):
    path = tmp_path / "override.yaml"
    path.write_text(yaml.safe_dump(override))
    with pytest.raises(Exception) as err:  # ValueError from softarm, WorkflowError from the schema
        checked_config(path)
    assert_refused(err.value, expected)


def test_bad_config_stops_before_any_job(workdir):
    # The schema's call in the Snakefile, end to end.
    override = {"grid": {"n": [2, 13]}}
    expected = ["13 is greater than the maximum of 12", "['grid']['n']"]
    assert_stopped_before_any_job(snakemake(workdir, "-n", overrides=override), expected, workdir)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("budget: smoke\ngrid: {n: [2]}\nbudget: paper\n", ["override.yaml: duplicate key 'budget' (line 3)"]),
        (
            "train:\n  a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n"
            + "".join(f"  a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]\n" for i in range(1, 10)),
            ["config holds over 10000 values once its YAML aliases are expanded"],
        ),
    ],
    ids=["duplicate key", "alias bomb"],
)
def test_a_config_file_snakemake_reads_leniently_is_refused_at_once(tmp_path, text, expected):
    path = tmp_path / "override.yaml"
    path.write_text(text)
    start = time.monotonic()
    with pytest.raises(ValueError) as err:
        checked_config(path)
    assert time.monotonic() - start < 10
    assert_refused(err.value, expected)


def test_a_config_file_snakemake_reads_leniently_stops_the_run_at_once(workdir):
    # The strict re-reading in common.smk, end to end: Snakemake alone would keep the last 'budget'.
    (workdir / "override.yaml").write_text("budget: smoke\ngrid: {n: [2]}\nbudget: paper\n")
    result = snakemake(workdir, "-n", "--configfile", "override.yaml", timeout=120)
    assert_stopped_before_any_job(result, ["override.yaml: duplicate key 'budget' (line 3)"], workdir)


def test_defaults_fill_missing_sections(workdir):
    config = (workdir / "config.yaml").read_text()
    (workdir / "config.yaml").write_text(
        config.split("# How evaluations act")[0] + "budgets:" + config.split("\nbudgets:")[1]
    )
    result = snakemake(workdir, "-n", "--config", "budget=smoke")
    assert result.returncode == 0, result.stderr


def test_lint_is_clean(workdir):
    result = snakemake(workdir, "--lint")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Congratulations, your workflow is in a good condition!" in result.stdout + result.stderr
