"""A checkpoint's actor as a controller: actor only, checked on load, the evaluator's numerics."""

import numpy as np
import pytest
import torch

from softarm.evaluation.trained import TrainedPolicy, load_policy
from softarm.rl.distribution import squash


def test_policy_loader_uses_actor_only(trained):
    for arch, path in trained.items():
        policy = load_policy(path, deterministic=True)
        assert (policy.arch, policy.n_sections, policy.update) == (arch, 3, 2)
        assert policy.agent.critic is None and policy.noise is None
        assert policy.env_config.task.f_max == 15.0
        state = np.random.default_rng(0).normal(size=(5, 21))
        a = policy.act(state, None)
        assert a.shape == (5, 9) and np.all(np.abs(a) <= 15.0)
        np.testing.assert_array_equal(a, policy.act(state, None))
        stochastic = load_policy(path)
        assert stochastic.noise == "normal"
        z = np.random.default_rng(3).standard_normal((5, 9))
        a1 = stochastic.act(state, z)
        np.testing.assert_array_equal(a1, stochastic.act(state, z))
        assert not np.allclose(a1, a)
        # f_max tanh(mu + sigma z), in float64: the one squash of the learners' Tanh-Gaussian.
        std = np.exp(stochastic.agent.log_std.detach().double().numpy()).reshape(-1)
        np.testing.assert_array_equal(a1, squash(stochastic.mean(state) + std * z, 15.0))


def test_mean_of_a_row_does_not_depend_on_the_batch(trained):
    policy = load_policy(trained["ppo"], deterministic=True)
    state = np.random.default_rng(1).normal(size=(130, 21))
    whole = policy.mean(state)
    np.testing.assert_array_equal(whole[[7, 129]], policy.mean(state[[7, 129]]))
    assert torch.get_num_threads() == 1


def test_env_config_override_keeps_the_trained_force_scale(trained):
    import dataclasses

    from softarm.rl.checkpoint import load_checkpoint

    payload = load_checkpoint(trained["ppo"])
    own = TrainedPolicy(payload)
    other = dataclasses.replace(own.env_config, task=dataclasses.replace(own.env_config.task, horizon=7))
    policy = TrainedPolicy(payload, env_config=other)
    assert policy.env_config.task.horizon == 7 and policy.f_max == own.f_max == 15.0


def test_policy_loader_checks_expected_arch_and_n(trained):
    assert load_policy(trained["ppo"], arch="ppo", n_sections=3).arch == "ppo"
    with pytest.raises(ValueError, match="is arch 'ppo', expected 'mappo'"):
        load_policy(trained["ppo"], arch="mappo")
    with pytest.raises(ValueError, match="expected n=8"):
        load_policy(trained["mappo"], n_sections=8)


def test_policy_rejects_wrong_state_width(trained):
    with pytest.raises(ValueError, match="shape"):
        load_policy(trained["mappo"]).act(np.zeros((2, 15)), None)


def test_a_local_observation_policy_observes_as_it_was_trained(tmp_path):
    """The actor is built with the checkpoint's env.observation, whatever env it is evaluated in."""
    from softarm.config import EnvConfig
    from softarm.rl.checkpoint import load_checkpoint
    from softarm.rl.train import resolve_spec, train
    from tests.rl.rl_helpers import write_config

    config = write_config(
        tmp_path / "c.yaml",
        budget={"updates": 1, "rollout_steps": 32, "num_arms": 4, "checkpoint_every": 1},
        env={"observation": {"kind": "local", "neighbours": 1}},
        train={"messages": "neighbours"},
    )
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
        train(resolve_spec("mappo", 3, 0, "smoke", config), tmp_path / "run", progress=False)
    payload = load_checkpoint(tmp_path / "run" / "checkpoints" / "update_00001.pt")
    own, in_full = TrainedPolicy(payload, deterministic=True), TrainedPolicy(payload, True, env_config=EnvConfig())
    assert own.agent.obs_dim == in_full.agent.obs_dim == 24 and in_full.env_config.observation.kind == "full"
    state = np.random.default_rng(0).normal(size=(4, 21))
    np.testing.assert_array_equal(own.act(state, None), in_full.act(state, None))
