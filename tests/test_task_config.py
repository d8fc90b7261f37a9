"""The task family's options and the element count: defaults, checks by key, the workflow's checks."""

import pytest

from softarm.config import EnvConfig, from_mapping, to_dict
from softarm.configcheck import validate_workflow_config
from softarm.configfile import env_config, load_config
from softarm.rl.resume import same_configuration
from tests.test_config import ROOT

WORKFLOW = {"budget": "default", "grid": {"n": [2, 12], "archs": ["ppo"]}}


def test_the_defaults_are_the_papers_task():
    config = EnvConfig()
    assert not config.varies
    assert (config.task.target_mode, config.task.start, config.task.success) == ("fixed", "rest", "reach")
    assert config.physics.n_elements == 12 and config.disturbance.node == 6
    assert not config.disturbance.varies and not config.failure.varies


def test_a_checkpoint_from_before_the_family_has_the_same_configuration():
    """Resume: an env setting the checkpoint's code did not have counts as its default."""
    wanted = {"env": to_dict(EnvConfig()), "train": {}}
    found = {"env": to_dict(EnvConfig()), "train": {}}
    for section, keys in (
        ("task", ("target_mode", "target_theta", "target_phi", "target_frequency", "start", "start_theta")),
        ("task", ("success", "hold_steps")),
        ("physics", ("n_elements",)),
        ("disturbance", ("step_range", "impulse_range", "random_direction")),
        ("failure", ("random_actuator", "step_range")),
    ):
        for key in keys:
            del found["env"][section][key]
    from softarm.rl.hparams import Hyperparams

    wanted["train"] = found["train"] = to_dict(Hyperparams())
    assert same_configuration(found, wanted)


RANGE_ERRORS = [
        ({"task": {"target_mode": "random"}}, "env.task.target_mode must be one of fixed, sampled, moving; got 'random'"),  # noqa: E501
        ({"task": {"start": "bent"}}, "env.task.start must be one of rest, perturbed; got 'bent'"),
        ({"task": {"success": "stay"}}, "env.task.success must be one of reach, hold, none; got 'stay'"),
        ({"task": {"target_theta": [1.5, 0.3]}}, "env.task.target_theta must be [low, high] with low <= high, got [1.5, 0.3]"),  # noqa: E501
        ({"task": {"target_theta": [0.3, 4.0]}}, "env.task.target_theta[1] must be in [0, 3.14159], got 4.0"),
        ({"task": {"target_theta": [0.3]}}, "env.task.target_theta must be a list of 2 numbers, got [0.3]"),
        ({"task": {"target_phi": [-3.0, 4.0]}}, "env.task.target_phi must be at most 2 pi wide, got [-3.0, 4.0]"),
        ({"task": {"target_frequency": 0}}, "env.task.target_frequency must be in (0, 100], got 0.0"),
        ({"task": {"start_theta": [-0.1, 0.5]}}, "env.task.start_theta[0] must be in [0, 3.14159], got -0.1"),
        ({"task": {"hold_steps": 0}}, "env.task.hold_steps must be an integer in 1..1000000, got 0"),
        ({"task": {"success": "hold", "hold_steps": 1001}}, "env.task.hold_steps=1001 must be at most task.horizon=1000"),  # noqa: E501
        ({"physics": {"n_elements": 0}}, "env.physics.n_elements must be an integer in 1..1000, got 0"),
        ({"physics": {"n_elements": 24.0}}, "env.physics.n_elements must be an integer, got 24.0"),
        ({"physics": {"n_elements": 4}}, "env.disturbance.node=6 must be at most physics.n_elements=4"),
        ({"disturbance": {"step_range": [40, 10]}}, "env.disturbance.step_range must be [low, high] with low <= high"),
        ({"disturbance": {"step_range": [0, 2.5]}}, "env.disturbance.step_range[1] must be an integer, got 2.5"),
        ({"disturbance": {"impulse_range": [0, 2e4]}}, "env.disturbance.impulse_range[1] must be in [0, 10000]"),
        (
            {"disturbance": {"force": [0, 0, 0], "impulse_range": [1, 2]}},
            "env.disturbance.impulse_range needs a direction: a nonzero disturbance.force or random_direction: true",
        ),
        (
            {"task": {"control_dt": 1e-4}, "physics": {"dt": 1e-4}, "disturbance": {"impulse_range": [1, 2000]}},
            "env.disturbance.impulse_range[1]=2000.0 N s over task.control_dt=0.0001 s is a force over 1e7 N",
        ),
        ({"disturbance": {"random_direction": 1}}, "env.disturbance.random_direction must be true or false, got 1"),
        ({"failure": {"random_actuator": True, "actuator": 0}}, "env.failure.actuator=0 and failure.random_actuator"),
        ({"failure": {"step_range": [5, -1]}}, "env.failure.step_range[1] must be in [0, 1e6], got -1"),
]  # fmt: skip


@pytest.mark.parametrize("values, message", RANGE_ERRORS)
def test_task_options_out_of_range_are_refused_by_key(values, message):
    with pytest.raises(ValueError) as err:
        env_config({"env": values})
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_workflow_checks_the_element_count_and_actuator_for_every_n():
    env = {"physics": {"n_elements": 8, "dt": 2.5e-4}, "disturbance": {"node": 4}}
    with pytest.raises(ValueError) as err:
        validate_workflow_config({**WORKFLOW, "env": env})
    assert str(err.value) == (
        "env.physics.n_elements=8 must be at least n_sections=12 (one forcing node per section) (n = 12 is in grid.n)"
    )
    validate_workflow_config({**WORKFLOW, "grid": {"n": [2, 8]}, "env": env})
    # A failed actuator drawn per episode is one of every n's; a fixed one must exist for each.
    validate_workflow_config({**WORKFLOW, "env": {"failure": {"random_actuator": True}}})
    with pytest.raises(ValueError, match=r"failure.actuator must be in 0..1 for n_sections=2, got 5 \(n = 2"):
        validate_workflow_config({**WORKFLOW, "env": {"failure": {"actuator": 5}}})


def test_the_workspace_override_is_the_family_with_hold_and_varying_pushes_and_failures():
    override = load_config(ROOT / "workflow/overrides/workspace.yaml")
    env = from_mapping(EnvConfig, override["env"], prefix="env")
    assert (env.task.target_mode, env.task.success, env.task.hold_steps) == ("sampled", "hold", 50)
    assert env.disturbance.varies and env.failure.varies and env.failure.random_actuator
    assert override["grid"]["n"] == [2, 4, 8, 12] and len(override["grid"]["seeds"]) == 5
    assert set(override["grid"]["archs"]) == {"ppo", "mappo", "ippo", "mappo_nomsg"}
