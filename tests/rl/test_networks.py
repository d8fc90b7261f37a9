import numpy as np
import pytest
import torch
from torch import nn

from softarm.envs.core import agent_observations
from softarm.rl.hparams import Hyperparams
from softarm.rl.networks import DistributedMAPPO, StackedLinear


def apply_one(seq: nn.Sequential, x: torch.Tensor, k: int) -> torch.Tensor:
    """Run slice k of a stacked MLP as a plain MLP on x [B, in]."""
    for layer in seq:
        if isinstance(layer, StackedLinear):
            k_eff = 0 if layer.weight.shape[0] == 1 else k
            x = x @ layer.weight[k_eff] + layer.bias[k_eff]
        else:
            x = layer(x)
    return x


@pytest.mark.parametrize("n", [1, 2, 5])
@pytest.mark.parametrize("shared", [False, True])
def test_batched_mappo_actors_equal_per_agent_loop(n, shared):
    torch.manual_seed(1)
    agent = DistributedMAPPO(n, Hyperparams(shared_actors=shared)).double()
    for p in agent.parameters():  # make every slice differ, output layer included
        p.data.normal_(0.0, 0.3)
    state = np.random.default_rng(0).normal(size=(7, 6 * n + 3))
    o = torch.from_numpy(agent_observations(state, n))
    m = [apply_one(agent.encoder, o[:, j, 1:10], 0) for j in range(n)]
    for i in range(n):
        others = [m[j] for j in range(n) if j != i]
        pooled = torch.stack(others).mean(0) if others else torch.zeros_like(m[i])
        c_i = apply_one(agent.aggregator, pooled, 0)
        mean_i = apply_one(agent.actor, torch.cat([o[:, i], c_i], dim=-1), i)
        batched = agent.mean(torch.from_numpy(state))[:, i]
        torch.testing.assert_close(batched, mean_i, atol=1e-6, rtol=0)
    if n > 1 and not shared:
        assert not torch.allclose(agent.actor[0].weight[0], agent.actor[0].weight[1])


def test_observations_match_the_env():
    n = 4
    agent = DistributedMAPPO(n, Hyperparams())
    state = np.random.default_rng(2).normal(size=(3, 6 * n + 3)).astype(np.float32)
    np.testing.assert_array_equal(agent.observations(torch.from_numpy(state)).numpy(), agent_observations(state, n))


def test_one_value_and_one_action_block_per_agent():
    n = 3
    torch.manual_seed(0)
    agent = DistributedMAPPO(n, Hyperparams())
    s = torch.randn(1, 6 * n + 3)
    assert agent.value(s).shape == (1, n)
    assert agent.mean(s).shape == (1, n, 3)
