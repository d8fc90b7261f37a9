"""The budget presets: defined once, overridden field by field, bad overrides named."""

import pytest

from softarm.budgets import PRESETS, EvalBudget, TrainBudget, resolve_preset


def test_an_override_changes_only_its_field():
    config = {"budgets": {"paper": {"train": {"updates": 50}, "evaluate": {"baseline_episodes": 7}}}}
    paper = resolve_preset(config, "paper")
    assert paper.train == TrainBudget(50, 2000, 32, 200)
    assert paper.evaluate == EvalBudget(10_000, 7, 100, 200, 20)
    assert resolve_preset(config, "smoke") == PRESETS["smoke"]
    assert resolve_preset({}, "default") == resolve_preset({"budgets": None}, "default") == PRESETS["default"]


@pytest.mark.parametrize(
    ("config", "name", "message"),
    [
        ({}, "huge", "budget must be one of smoke, default, paper; got 'huge'"),
        ({"budgets": []}, "smoke", "budgets must be a mapping"),
        ({"budgets": {"smoke": 3}}, "smoke", "budgets.smoke must be a mapping"),
        ({"budgets": {"smoke": {"trian": {}}}}, "smoke", "unknown key budgets.smoke.trian (allowed: evaluate, train)"),
        ({"budgets": {"smoke": {"train": {"update": 2}}}}, "smoke", "unknown key budgets.smoke.train.update"),
        (
            {"budgets": {"smoke": {"evaluate": {"episodes": 2.5}}}},
            "smoke",
            "budgets.smoke.evaluate.episodes must be an integer, got 2.5",
        ),
        (
            {"budgets": {"smoke": {"evaluate": {"step_episodes": 0}}}},
            "smoke",
            "evaluate.step_episodes must be an integer in 1..100000, got 0",
        ),
        (
            {"budgets": {"smoke": {"train": {"num_arms": 0}}}},
            "smoke",
            "budget.num_arms must be an integer in 1..4096, got 0",
        ),
    ],
)
def test_bad_overrides_name_the_key(config, name, message):
    with pytest.raises(ValueError) as err:
        resolve_preset(config, name)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_steps_and_the_runtime_a_cluster_job_asks_for_grow_with_the_budget():
    smoke, default, paper = (PRESETS[name].train for name in ("smoke", "default", "paper"))
    assert (default.steps_per_arm, default.env_steps) == (63, 300 * 63 * 32)  # 2000 rounded up to 32 arms
    assert smoke.runtime_minutes < default.runtime_minutes < paper.runtime_minutes
    # 13x the slowest update measured (1.81 s per 2016 steps), plus the start-up allowance.
    assert paper.runtime_minutes >= 15 + 13 * 1.81 * paper.updates / 60


def test_every_preset_evaluates_checkpoints_that_exist():
    for preset in PRESETS.values():
        assert preset.evaluate.curve_every % preset.train.checkpoint_every == 0
    assert PRESETS["default"].train.updates // PRESETS["default"].evaluate.curve_every == 12
