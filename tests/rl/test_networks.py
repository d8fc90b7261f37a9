import numpy as np
import pytest
import torch
from torch import nn

from softarm.config import ARCHS, ObservationParams, base_arch
from softarm.envs.observations import agent_observations
from softarm.rl.hparams import Hyperparams
from softarm.rl.networks import DistributedMAPPO, IndependentPPO, StackedLinear, build_agent, observation_index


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
    base = base_arch(arch)  # a reward variant has its base's modules
    assert agent.arch == base and agent.heads == (1 if base == "ppo" else 3) and agent.team_reward == (base == "ppo")
    s = torch.randn(2, 6 * 3 + 3)
    assert agent.mean(s).reshape(2, -1).shape == (2, 9) and agent.value(s).shape == (2, agent.heads)
    actor_side = build_agent(arch, 3, Hyperparams(), critic=False)
    assert actor_side.critic is None


def local(k: int) -> ObservationParams:
    return ObservationParams(kind="local", neighbours=k)


def randomised(agent: nn.Module, seed: int = 0) -> nn.Module:
    """``agent`` in float64 with every parameter drawn afresh, so that no slice or path is ~0."""
    torch.manual_seed(seed)
    agent = agent.double()
    for p in agent.parameters():
        p.data.normal_(0.0, 0.3)
    return agent


def old_mappo_mean(agent: DistributedMAPPO, s: torch.Tensor) -> torch.Tensor:
    """MAPPO's actor means computed the way the paper's (full, mean-field) MAPPO always has."""
    n = agent.n
    index = observation_index(n)
    ids = (torch.arange(n, dtype=torch.float32) / max(n - 1, 1)).unsqueeze(-1)
    obs = torch.cat([ids.unsqueeze(1).expand(n, s.shape[0], 1), s[:, index].transpose(0, 1)], dim=-1)
    m = agent.encoder(s[:, index[:, :9]])
    c = agent.aggregator((m.sum(dim=-2, keepdim=True) - m) / (n - 1))
    return agent.actor(torch.cat([obs, c.transpose(0, 1)], dim=-1)).transpose(0, 1)


@pytest.mark.parametrize("arch", ["mappo", "mappo_nomsg", "ippo"])
def test_full_observation_and_mean_field_messages_are_bit_identical_to_the_papers(arch):
    """The defaults, named or not, build the same parameters from the same seed and the same outputs, bit for bit."""
    n = 4
    state = torch.from_numpy(np.random.default_rng(5).normal(size=(64, 6 * n + 3)).astype(np.float32))
    torch.manual_seed(7)
    default = build_agent(arch, n, Hyperparams())
    torch.manual_seed(7)
    named = build_agent(arch, n, Hyperparams(messages="mean_field", message_rounds=1), observation=ObservationParams())
    assert default.state_dict().keys() == named.state_dict().keys()
    for key, value in default.state_dict().items():
        assert torch.equal(value, named.state_dict()[key]), key
    assert torch.equal(default.mean(state), named.mean(state)) and torch.equal(default.value(state), named.value(state))
    assert default.obs_dim == 6 * n + 4
    assert default.actor[0].weight.shape[-2] == 6 * n + 4 + (0 if arch == "ippo" else 16)
    if arch == "mappo":
        assert default.encoder[0].weight.shape[-2] == 9
        assert torch.equal(default.mean(state), old_mappo_mean(default, state))


@pytest.mark.parametrize("arch", ["mappo", "mappo_nomsg", "ippo"])
@pytest.mark.parametrize("k", [0, 1, 3])
def test_local_observations_of_the_network_are_the_envs(arch, k):
    n = 4
    agent = build_agent(arch, n, Hyperparams(), observation=local(k))
    state = np.random.default_rng(2).normal(size=(3, 6 * n + 3)).astype(np.float32)
    expected = agent_observations(state, n, local(k))
    assert agent.obs_dim == 10 + 14 * k == expected.shape[-1]
    np.testing.assert_array_equal(agent.observations(torch.from_numpy(state)).numpy(), expected)
    major = agent.agent_major_observations(torch.from_numpy(state)).transpose(0, 1)
    np.testing.assert_array_equal(major.numpy(), expected)
    assert agent.actor[0].weight.shape[-2] == 10 + 14 * k + (0 if arch == "ippo" else Hyperparams().msg_dim)
    if arch == "mappo":  # the sender encodes its own o_j without the id: p_j, f_j, g, its window, its mask
        assert agent.encoder[0].weight.shape[-2] == 9 + 14 * k
    if arch == "ippo":  # IPPO's critics are on the local o_i too
        assert agent.critic[0].weight.shape[-2] == 10 + 14 * k
    else:  # the centralised critic keeps s
        assert agent.critic[0].weight.shape[-2] == 6 * n + 3


def perturbed_sections(agent: nn.Module, n: int, arch_output: str = "mean", seed: int = 0) -> np.ndarray:
    """[n, n] bool: entry (i, j) is whether changing section j's p_j and f_j (in s) changes agent i's
    actor mean (or, with ``arch_output="value"``, its value), for a random batch of states."""
    rng = np.random.default_rng(seed)
    s = torch.from_numpy(rng.normal(size=(16, 6 * n + 3)))
    out = getattr(agent, arch_output)
    with torch.no_grad():
        base = out(s)
        reached = np.zeros((n, n), dtype=bool)
        for j in range(n):
            moved = s.clone()
            moved[:, 3 * j : 3 * j + 3] += torch.from_numpy(rng.normal(size=(16, 3)))
            moved[:, 3 * n + 3 * j : 3 * n + 3 * j + 3] += torch.from_numpy(rng.normal(size=(16, 3)))
            changed = out(moved) != base
            reached[:, j] = changed.reshape(16, n, -1).any(dim=-1).any(dim=0).numpy()
    return reached


def within(n: int, reach: int) -> np.ndarray:
    i, j = np.indices((n, n))
    return np.abs(i - j) <= reach


@pytest.mark.parametrize("arch", ["mappo_nomsg", "ippo"])
@pytest.mark.parametrize("k", [0, 1])
def test_without_messages_a_local_actor_sees_only_its_window(arch, k):
    """k = 0, messages off: no remote p_j, f_j reaches actor i (nor IPPO's critic i); k = 1: only i +- 1."""
    n = 5
    agent = randomised(build_agent(arch, n, Hyperparams(), observation=local(k)))
    np.testing.assert_array_equal(perturbed_sections(agent, n), within(n, k))
    if arch == "ippo":
        np.testing.assert_array_equal(perturbed_sections(agent, n, "value"), within(n, k))
    else:  # the centralised critic sees every section
        assert perturbed_sections(agent, n, "value").all()


@pytest.mark.parametrize("k", [0, 1])
@pytest.mark.parametrize("rounds", [1, 2, 3])
def test_neighbour_messages_carry_section_j_to_agent_i_exactly_within_k_plus_r(k, rounds):
    n = 8
    hp = Hyperparams(messages="neighbours", message_rounds=rounds)
    agent = randomised(build_agent("mappo", n, hp, observation=local(k)), seed=rounds)
    np.testing.assert_array_equal(perturbed_sections(agent, n, seed=k), within(n, k + rounds))


@pytest.mark.parametrize("shared", [False, True])
def test_mean_field_messages_carry_every_section_to_a_purely_local_agent(shared):
    n = 5
    agent = randomised(build_agent("mappo", n, Hyperparams(shared_actors=shared), observation=local(0)))
    assert perturbed_sections(agent, n).all()
    assert not perturbed_sections(randomised(build_agent("mappo_nomsg", n, Hyperparams(), observation=local(0))), n)[
        ~np.eye(n, dtype=bool)
    ].any()


@pytest.mark.parametrize("n", [1, 2, 5])
def test_one_round_of_neighbour_messages_is_the_papers_formula_on_a_chain(n):
    """c_i = f_agg(mean over i-1, i+1 of f_enc(x_j)); with r = 2 the neighbours relay m_j + c_j."""
    agent = randomised(build_agent("mappo", n, Hyperparams(messages="neighbours", message_rounds=2)))
    state = torch.from_numpy(np.random.default_rng(1).normal(size=(7, 6 * n + 3)))
    o = torch.from_numpy(agent_observations(state.numpy(), n))
    m = [apply_one(agent.encoder, o[:, j, 1:10], 0) for j in range(n)]

    def hear(values):
        return [
            apply_one(agent.aggregator, torch.stack([values[j] for j in (i - 1, i + 1) if 0 <= j < n]).mean(0), 0)
            if n > 1
            else apply_one(agent.aggregator, torch.zeros_like(values[i]), 0)
            for i in range(n)
        ]

    first = hear(m)
    second = hear([m[j] + first[j] for j in range(n)])
    for i in range(n):
        expected = apply_one(agent.actor, torch.cat([o[:, i], second[i]], dim=-1), i)
        torch.testing.assert_close(agent.mean(state)[:, i], expected, atol=1e-10, rtol=0)


def test_message_options_are_refused_by_key():
    with pytest.raises(ValueError, match=r"^train\.messages must be one of mean_field, neighbours, got 'star'$"):
        Hyperparams(messages="star")
    for rounds in (0, 12, True):
        with pytest.raises(ValueError, match=r"^train\.message_rounds must be an integer in 1\.\.11"):
            Hyperparams(messages="neighbours", message_rounds=rounds)
    with pytest.raises(ValueError, match=r"^train\.message_rounds applies to train\.messages: neighbours"):
        Hyperparams(message_rounds=2)


def test_a_local_observation_beyond_the_arm_is_refused_when_the_agent_is_built():
    with pytest.raises(ValueError, match=r"observation\.neighbours must be in 0\.\.3 for n_sections=4, got 4"):
        build_agent("mappo", 4, Hyperparams(), observation=local(4))
    assert build_agent("ppo", 4, Hyperparams(), observation=local(4)).actor[0].weight.shape[-2] == 6 * 4 + 3
