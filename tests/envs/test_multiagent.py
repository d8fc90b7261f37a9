"""PettingZoo view: API test, per-agent observations and rewards of the same arm."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from softarm.config import EnvConfig, ObservationParams
from softarm.envs import ArmBatch, parallel_env


@pytest.mark.parametrize("n", [1, 3, 8])
def test_parallel_api_test_passes(n):
    parallel_api_test(parallel_env(n_sections=n), num_cycles=1100)


def test_agents_see_o_i_and_get_r_i_of_the_shared_arm():
    n = 3
    env = parallel_env(n_sections=n, scenario="nominal")
    obs, _ = env.reset(seed=0)
    assert env.agents == ["section_0", "section_1", "section_2"]
    assert obs["section_1"].shape == (6 * n + 4,)
    actions = {agent: np.full(3, 2.0 * (i + 1)) for i, agent in enumerate(env.agents)}
    obs, rewards, _term, _trunc, _ = env.step(actions)

    batch = ArmBatch(n, 1, autoreset=False)
    batch.reset()
    result = batch.step(np.concatenate([actions[a] for a in env.possible_agents])[None])
    expected_obs = batch.agent_observations(result.state)[0]
    for i, agent in enumerate(env.possible_agents):
        np.testing.assert_array_equal(obs[agent], expected_obs[i])
        assert rewards[agent] == result.agent_rewards[0, i]
    np.testing.assert_array_equal(env.state(), result.state[0])


def test_batched_multi_agent_form_is_b_by_n_by_d():
    batch = ArmBatch(4, 5)
    state = batch.reset()
    assert batch.agent_observations(state).shape == (5, 4, 28)
    result = batch.step(np.zeros((5, 12)))
    assert result.agent_rewards.shape == (5, 4)


@pytest.mark.parametrize("k", [0, 1])
def test_local_observation_in_the_parallel_env(k):
    config = EnvConfig(observation=ObservationParams(kind="local", neighbours=k))
    env = parallel_env(n_sections=4, config=config)
    parallel_api_test(env, num_cycles=3)
    obs, _ = env.reset(seed=0)
    assert env.observation_space("section_0").shape == (10 + 14 * k,) == obs["section_2"].shape
    expected = ArmBatch(4, 1, config=config).agent_observations(env.state()[None])[0]
    np.testing.assert_array_equal(obs["section_3"], expected[3])
