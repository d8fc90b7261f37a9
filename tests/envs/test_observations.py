"""The state s and the agents' observations o_i: their layout, full and local."""

import numpy as np
import pytest

from softarm.config import EnvConfig, ObservationParams
from softarm.envs.core import ArmBatch
from softarm.envs.observations import agent_obs_dim, agent_observations, split_state

CONFIG = EnvConfig()


def test_state_layout_is_positions_forces_target():
    batch = ArmBatch(3, 2)
    state = batch.reset()
    assert state.shape == (2, 6 * 3 + 3)
    p, f, g = split_state(state, 3)
    np.testing.assert_allclose(p[0], batch.rest_positions[[4, 8, 12]])
    np.testing.assert_array_equal(f, 0.0)
    np.testing.assert_array_equal(g[1], CONFIG.task.target)


def test_agent_observation_layout():
    n = 3
    rng = np.random.default_rng(0)
    state = rng.normal(size=(2, 6 * n + 3))
    obs = agent_observations(state, n)
    assert obs.shape == (2, n, 6 * n + 4)
    p, f, g = split_state(state, n)
    for i in range(n):
        others = [j for j in range(n) if j != i]
        expected = np.concatenate([[i / (n - 1)], p[1, i], f[1, i], g[1], p[1, others].ravel(), f[1, others].ravel()])
        np.testing.assert_array_equal(obs[1, i], expected)


def test_full_observation_is_the_default_and_the_papers_o_i():
    """``full``, named or not, gives today's o_i entry for entry (and the same dtype and size)."""
    n = 4
    state = np.random.default_rng(3).normal(size=(5, 6 * n + 3))
    p, f, g = split_state(state, n)
    old = np.stack(
        [
            np.concatenate(
                [np.full((5, 1), i / (n - 1)), p[:, i], f[:, i], g]
                + [p[:, j] for j in range(n) if j != i]
                + [f[:, j] for j in range(n) if j != i],
                axis=1,
            )
            for i in range(n)
        ],
        axis=1,
    )
    for observation in (None, ObservationParams(), ObservationParams(kind="full")):
        obs = agent_observations(state, n, observation)
        assert obs.dtype == state.dtype and obs.shape == (5, n, agent_obs_dim(n, observation)) == (5, n, 6 * n + 4)
        np.testing.assert_array_equal(obs, old)
    batch = ArmBatch(n, 5)
    np.testing.assert_array_equal(batch.agent_observations(state), old)
    assert batch.agent_obs_dim == 6 * n + 4


# Hand-written o_i of n = 4 under ``local`` for a state whose entries are their own indices
# (p_j = [3j, 3j+1, 3j+2], f_j = 12 + p_j, g = [24, 25, 26]); ``_`` is a padded entry (0).
_ = 0.0
LOCAL_K0 = [
    [0 / 3, 0, 1, 2, 12, 13, 14, 24, 25, 26],
    [1 / 3, 3, 4, 5, 15, 16, 17, 24, 25, 26],
    [2 / 3, 6, 7, 8, 18, 19, 20, 24, 25, 26],
    [3 / 3, 9, 10, 11, 21, 22, 23, 24, 25, 26],
]
#      id     p_i         f_i           g           p_{i-1}     p_{i+1}     f_{i-1}       f_{i+1}       mask
LOCAL_K1 = [
    [0 / 3, 0, 1, 2, 12, 13, 14, 24, 25, 26, _, _, _, 3, 4, 5, _, _, _, 15, 16, 17, 0, 1],
    [1 / 3, 3, 4, 5, 15, 16, 17, 24, 25, 26, 0, 1, 2, 6, 7, 8, 12, 13, 14, 18, 19, 20, 1, 1],
    [2 / 3, 6, 7, 8, 18, 19, 20, 24, 25, 26, 3, 4, 5, 9, 10, 11, 15, 16, 17, 21, 22, 23, 1, 1],
    [3 / 3, 9, 10, 11, 21, 22, 23, 24, 25, 26, 6, 7, 8, _, _, _, 18, 19, 20, _, _, _, 1, 0],
]


@pytest.mark.parametrize("k, expected", [(0, LOCAL_K0), (1, LOCAL_K1)])
def test_local_observation_holds_exactly_the_sections_within_k(k, expected):
    n = 4
    observation = ObservationParams(kind="local", neighbours=k)
    state = np.arange(6 * n + 3, dtype=np.float64)[None].repeat(2, axis=0)
    obs = agent_observations(state, n, observation)
    assert obs.shape == (2, n, 10 + 14 * k) and agent_obs_dim(n, observation) == 10 + 14 * k
    np.testing.assert_array_equal(obs[0], np.array(expected))
    np.testing.assert_array_equal(obs[1], obs[0])
    batch = ArmBatch(n, 2, config=EnvConfig(observation=observation))
    assert batch.agent_obs_dim == 10 + 14 * k
    np.testing.assert_array_equal(batch.agent_observations(state), obs)


def test_local_observation_of_k_n_minus_1_sees_every_section_once():
    """At k = n - 1 each window runs past an end, and every agent sees all n sections, each once."""
    n, k = 3, 2
    observation = ObservationParams(kind="local", neighbours=k)
    state = np.random.default_rng(0).normal(size=(1, 6 * n + 3))
    p, f, _ = split_state(state, n)
    obs = agent_observations(state, n, observation)[0]
    for i in range(n):
        mask = obs[i, 10 + 12 * k :]
        window_p = obs[i, 10 : 10 + 6 * k].reshape(2 * k, 3)
        window_f = obs[i, 10 + 6 * k : 10 + 12 * k].reshape(2 * k, 3)
        assert mask.sum() == n - 1
        np.testing.assert_array_equal(window_p[mask == 0], 0.0)
        np.testing.assert_array_equal(window_f[mask == 0], 0.0)
        seen_p = np.concatenate([obs[i, 1:4], window_p[mask == 1].ravel()])
        seen_f = np.concatenate([obs[i, 4:7], window_f[mask == 1].ravel()])
        np.testing.assert_array_equal(np.sort(seen_p), np.sort(p.ravel()))
        np.testing.assert_array_equal(np.sort(seen_f), np.sort(f.ravel()))


@pytest.mark.parametrize("n, k", [(1, 1), (4, 4), (2, 5)])
def test_local_neighbours_beyond_n_minus_1_are_refused_by_key(n, k):
    observation = ObservationParams(kind="local", neighbours=k)
    message = rf"^observation\.neighbours must be in 0\.\.{n - 1} for n_sections={n}, got {k}$"
    with pytest.raises(ValueError, match=message):
        agent_observations(np.zeros((1, 6 * n + 3)), n, observation)
    with pytest.raises(ValueError, match=message):
        ArmBatch(n, 1, config=EnvConfig(observation=observation)).agent_obs_dim  # noqa: B018
