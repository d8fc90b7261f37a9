import numpy as np
import pytest
import torch
from torch import nn

from softarm.config import ARCHS
from softarm.envs.core import agent_observations
from softarm.rl.hparams import Hyperparams
from softarm.rl.networks import DistributedMAPPO, IndependentPPO, StackedLinear, build_agent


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


@pytest.mark.parametrize("n", [1, 2, 5])
@pytest.mark.parametrize("shared", [False, True])
def test_ippo_actor_and_critic_i_see_only_o_i(n, shared):
    torch.manual_seed(1)
    agent = IndependentPPO(n, Hyperparams(shared_actors=shared)).double()
    for p in agent.parameters():
        p.data.normal_(0.0, 0.3)
    state = np.random.default_rng(0).normal(size=(7, 6 * n + 3))
    o = torch.from_numpy(agent_observations(state, n))
    s = torch.from_numpy(state)
    assert agent.mean(s).shape == (7, n, 3) and agent.value(s).shape == (7, n)
    assert agent.mean(s.reshape(7, 1, -1)).shape == (7, 1, n, 3) and agent.value(s.reshape(7, 1, -1)).shape == (7, 1, n)
    for i in range(n):
        torch.testing.assert_close(agent.mean(s)[:, i], apply_one(agent.actor, o[:, i], i), atol=1e-6, rtol=0)
        torch.testing.assert_close(agent.value(s)[:, i], apply_one(agent.critic, o[:, i], i)[:, 0], atol=1e-6, rtol=0)
    assert agent.actor[0].weight.shape[0] == (1 if shared else n) and agent.critic[0].weight.shape[0] == n
    assert agent.team_reward is False and agent.heads == n and agent.arch == "ippo"


def test_mappo_without_messages_is_mappo_with_c_zero():
    n = 4
    torch.manual_seed(2)
    agent = build_agent("mappo_nomsg", n, Hyperparams()).double()
    for p in agent.parameters():
        p.data.normal_(0.0, 0.3)
    state = np.random.default_rng(1).normal(size=(5, 6 * n + 3))
    o = torch.from_numpy(agent_observations(state, n))
    zeros = torch.zeros(5, Hyperparams().msg_dim, dtype=torch.float64)
    for i in range(n):
        expected = apply_one(agent.actor, torch.cat([o[:, i], zeros], dim=-1), i)
        torch.testing.assert_close(agent.mean(torch.from_numpy(state))[:, i], expected, atol=1e-6, rtol=0)
    assert agent.arch == "mappo_nomsg" and agent.value(torch.from_numpy(state)).shape == (5, n)
    assert not any(name.startswith(("encoder", "aggregator")) for name in agent.state_dict())
    # The same actors and critic as MAPPO's, shape for shape.
    mappo = build_agent("mappo", n, Hyperparams())
    shapes = {k: v.shape for k, v in mappo.state_dict().items() if k.startswith(("actor", "critic", "log_std"))}
    assert {k: v.shape for k, v in agent.state_dict().items()} == shapes
    assert len(agent.actor_parameters()) == len(list(agent.actor.parameters())) + 1


@pytest.mark.parametrize("arch", ARCHS)
def test_every_arch_builds_with_its_reward_and_heads(arch):
    agent = build_agent(arch, 3, Hyperparams())
    assert agent.arch == arch and agent.heads == (1 if arch == "ppo" else 3) and agent.team_reward == (arch == "ppo")
    s = torch.randn(2, 6 * 3 + 3)
    assert agent.mean(s).reshape(2, -1).shape == (2, 9) and agent.value(s).shape == (2, agent.heads)
    actor_side = build_agent(arch, 3, Hyperparams(), critic=False)
    assert actor_side.critic is None
