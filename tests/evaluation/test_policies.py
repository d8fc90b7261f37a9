"""Controllers: the baselines' shapes and bounds, and the one factory with its errors."""

from pathlib import Path

import numpy as np
import pytest

from softarm.config import EnvConfig, TaskParams
from softarm.envs.core import ArmBatch
from softarm.evaluation.policies import (
    PolicySpec,
    RandomPolicy,
    ScriptedPolicy,
    make_policy,
)
from softarm.evaluation.trained import TrainedPolicy


def test_random_policy_maps_uniform_noise_onto_the_force_box():
    state = ArmBatch(3, 4).reset()
    u = np.random.default_rng(1).uniform(size=(4, 9))
    a = RandomPolicy(3).act(state, u)
    assert a.shape == (4, 9)
    assert np.abs(a).max() <= 15.0
    np.testing.assert_array_equal(a, 15.0 * (2.0 * u - 1.0))
    assert np.abs(a).std() > 1.0
    assert RandomPolicy(3).noise == "uniform"


def test_scripted_policy_pushes_the_tip_toward_the_target():
    batch = ArmBatch(2, 1)
    state = batch.reset()
    policy = ScriptedPolicy(2)
    assert policy.noise is None
    np.testing.assert_allclose(policy.reference[-1], batch.target)
    forces = policy.act(state, None).reshape(2, 3)
    direction = batch.target - batch.rest_positions[-1]
    assert forces[1] @ direction > 0
    assert np.abs(forces).max() <= 15.0


def test_make_policy_builds_every_kind(trained):
    config = EnvConfig(task=TaskParams(horizon=40))
    scripted = make_policy(PolicySpec(policy="scripted", n=4, env_config=config))
    assert isinstance(scripted, ScriptedPolicy) and scripted.env_config is config and scripted.arch == "scripted"
    random = make_policy(PolicySpec(policy="random", n=2, arch="random"))
    assert isinstance(random, RandomPolicy) and random.n_sections == 2 and random.env_config == EnvConfig()
    trained_policy = make_policy(
        PolicySpec(checkpoint=trained["mappo"], n=3, arch="mappo", deterministic=True, env_config=config)
    )
    assert isinstance(trained_policy, TrainedPolicy) and trained_policy.noise is None
    assert trained_policy.env_config is config
    assert make_policy(PolicySpec(checkpoint=trained["ppo"])).env_config.task.horizon != 40


@pytest.mark.parametrize(
    "spec, error, message",
    [
        (PolicySpec(), ValueError, "exactly one of --checkpoint and --policy"),
        (PolicySpec(checkpoint=Path("a.pt"), policy="random"), ValueError, "exactly one of --checkpoint and --policy"),
        (PolicySpec(policy="greedy", n=2), ValueError, "--policy must be one of random, scripted"),
        (PolicySpec(policy="random"), ValueError, "--policy needs --n"),
        (
            PolicySpec(policy="random", n=2, arch="ppo"),
            ValueError,
            "--arch 'ppo' does not match --policy 'random'",
        ),
        (PolicySpec(policy="random", n=2, deterministic=True), ValueError, "--deterministic has no meaning"),
        (PolicySpec(checkpoint=Path("nope.pt")), FileNotFoundError, "checkpoint nope.pt does not exist"),
    ],
)
def test_make_policy_names_the_flag_of_a_bad_spec(spec, error, message):
    with pytest.raises(error, match=message):
        make_policy(spec)


@pytest.mark.parametrize("n", [2, 8, 12])
def test_scripted_policy_reaches_and_holds_sampled_targets(n):
    """Its reference is each episode's own target (g read off the state): it reaches every target of
    the family, over the whole range of bending angles, and holds most for 50 steps."""
    from softarm.evaluation.runner import run_episodes

    reach = EnvConfig(task=TaskParams(target_mode="sampled"))
    episodes = run_episodes(ScriptedPolicy(n, reach), n, "nominal", 8, 0, config=reach).episodes
    assert np.ptp(episodes.column("target_theta").to_numpy()) > 0.8
    assert all(episodes.column("success").to_pylist())
    hold = EnvConfig(task=TaskParams(target_mode="sampled", success="hold"))
    held = run_episodes(ScriptedPolicy(n, hold), n, "nominal", 8, 0, config=hold).episodes
    assert np.mean(held.column("success").to_pylist()) >= 0.75


def test_scripted_policy_follows_a_moving_target():
    from softarm.evaluation.runner import run_episodes

    moving = EnvConfig(task=TaskParams(target_mode="moving", success="none"))
    tracked = run_episodes(ScriptedPolicy(8, moving), 8, "nominal", 4, 0, config=moving).episodes
    still = run_episodes(RandomPolicy(8, moving), 8, "nominal", 4, 0, config=moving).episodes
    assert np.mean(tracked.column("within_fraction").to_numpy()) > 0.2
    assert np.mean(tracked.column("mean_distance").to_numpy()) < 0.5 * np.mean(still.column("mean_distance").to_numpy())
