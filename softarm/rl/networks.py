"""Policy and value modules of the two architectures.

Both map the (normalised) global state s [*, 6n+3] to a Gaussian over pre-tanh actions
u [*, H, A] and to values [*, H], with H "heads" that each have their own reward, ratio and
advantage:

- :class:`CentralisedPPO`: H = 1, A = 3n (one joint agent, the team reward);
- :class:`DistributedMAPPO`: H = n, A = 3 (one head per agent, the per-agent rewards);
  ``messages=False`` is the ablation ``mappo_nomsg`` (c_i fixed at zero);
- :class:`IndependentPPO`: H = n, A = 3, the ablation ``ippo``: n actors and n critics, each
  on its own o_i, no messages, the per-agent rewards.

What o_i holds is ``env.observation`` (:class:`softarm.config.ObservationParams`): the paper's
``full`` observation or a ``local`` one; the per-agent modules gather it from s. The centralised
actor and every centralised critic see s either way.

The joint action is ``u.reshape(*, 3n)`` in both cases (agent i owns columns 3i..3i+2, the
env's layout), and the force is ``f_max * tanh(u)`` (:mod:`softarm.rl.distribution`).
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import torch
from torch import nn

from softarm.config import ObservationParams, base_arch
from softarm.envs.observations import agent_obs_dim, local_observation_layout, state_dim
from softarm.rl.hparams import Hyperparams


class StackedLinear(nn.Module):
    """``stack`` independent linear layers applied as one fused op: x [S, N, in] -> [S, N, out].

    ``stack == 1`` is one layer on x [*, in] (shared across any leading dims). The layout is
    agent-major so the op is a single ``baddbmm``/``addmm`` (bias fused, contiguous output),
    which keeps the Tanh that follows on the fast contiguous path.
    """

    def __init__(self, stack: int, in_dim: int, out_dim: int, gain: float) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(stack, in_dim, out_dim))
        self.bias = nn.Parameter(torch.zeros(stack, out_dim))
        for w in self.weight.data:
            nn.init.orthogonal_(w.T, gain=gain)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.weight.shape[0] == 1:
            flat = torch.addmm(self.bias[0], x.reshape(-1, x.shape[-1]), self.weight[0])
            return flat.reshape(*x.shape[:-1], flat.shape[-1])
        return torch.baddbmm(self.bias.unsqueeze(1), x, self.weight)


def mlp(in_dim: int, hidden: int, out_dim: int, out_gain: float, stack: int = 1, layers: int = 2) -> nn.Sequential:
    """``layers`` hidden Tanh layers of width ``hidden`` (orthogonal init, as in cleanrl)."""
    dims = [in_dim] + [hidden] * layers
    modules: list[nn.Module] = []
    for a, b in itertools.pairwise(dims):
        modules += [StackedLinear(stack, a, b, math.sqrt(2)), nn.Tanh()]
    modules.append(StackedLinear(stack, dims[-1], out_dim, out_gain))
    return nn.Sequential(*modules)


class CentralisedPPO(nn.Module):
    """One Tanh-Gaussian actor on s giving the joint action (3n), and V(s)."""

    arch = "ppo"
    team_reward = True  # its reward under train.reward: paper (softarm.rl.rollout.trains_on_team_reward)

    def __init__(self, n_sections: int, hp: Hyperparams, critic: bool = True) -> None:
        super().__init__()
        self.n = n_sections
        self.heads = 1
        dim = state_dim(n_sections)
        self.actor = mlp(dim, hp.actor_hidden, 3 * n_sections, 0.01)
        self.log_std = nn.Parameter(torch.full((1, 3 * n_sections), hp.init_log_std))
        self.log_std_bounds = (hp.log_std_min, hp.log_std_max)
        self.critic = mlp(dim, hp.critic_hidden, 1, 1.0) if critic else None

    def mean(self, s: torch.Tensor) -> torch.Tensor:
        """s [*, 6n+3] -> mean of u [*, 1, 3n]."""
        return self.actor(s).unsqueeze(-2)

    def value(self, s: torch.Tensor) -> torch.Tensor:
        """s [*, 6n+3] -> V(s) [*, 1]."""
        return self.critic(s)

    def actor_parameters(self) -> list[nn.Parameter]:
        return [*self.actor.parameters(), self.log_std]


def observation_index(n: int) -> torch.Tensor:
    """[n, 6n+3] state indices of o_i without its id: [p_i, f_i, g, p_-i, f_-i] (the env's order)."""
    p = np.arange(3 * n).reshape(n, 3)
    f = 3 * n + p
    g = np.arange(state_dim(n) - 3, state_dim(n))
    rows = []
    for i in range(n):
        others = [j for j in range(n) if j != i]
        rows.append(np.concatenate([p[i], f[i], g, p[others].ravel(), f[others].ravel()]))
    return torch.as_tensor(np.stack(rows), dtype=torch.long)


class PerAgent(nn.Module):
    """What the per-agent architectures share: n heads of 3 action dims, the per-agent rewards
    (under ``train.reward: paper``), and each agent's observation o_i gathered from s
    (``observation``: the paper's ``full`` o_i by default, or a ``local`` one, as
    :func:`softarm.envs.observations.agent_observations` defines them)."""

    team_reward = False

    def __init__(self, n_sections: int, observation: ObservationParams | None = None) -> None:
        super().__init__()
        n = self.n = self.heads = n_sections
        self.observation = observation = observation or ObservationParams()
        self.obs_dim = agent_obs_dim(n, observation)
        """Width of o_i: 6n+4 (full) or 10+14k (local)."""
        self.local = observation.kind == "local"
        if self.local:
            index, mask = local_observation_layout(n, observation.neighbours)
            self.register_buffer("obs_index", torch.as_tensor(index, dtype=torch.long), persistent=False)
            self.register_buffer("obs_mask", torch.as_tensor(mask, dtype=torch.float32), persistent=False)
        else:
            self.register_buffer("obs_index", observation_index(n), persistent=False)
        self.register_buffer(
            "ids", (torch.arange(n, dtype=torch.float32) / max(n - 1, 1)).unsqueeze(-1), persistent=False
        )

    @staticmethod
    def padded(s: torch.Tensor) -> torch.Tensor:
        """s [*, 6n+3] with one 0 appended [*, 6n+4]: what a local o_i reads beyond the arm's ends."""
        return torch.cat([s, s.new_zeros(*s.shape[:-1], 1)], dim=-1)

    def observations(self, s: torch.Tensor) -> torch.Tensor:
        """s [*, 6n+3] -> o [*, n, obs_dim]: o_i = [id_i, p_i, f_i, g, p_-i, f_-i] (full), or
        [id_i, p_i, f_i, g, the 2k neighbours' p and f, their mask] (local)."""
        if self.local:
            gathered = self.padded(s)[..., self.obs_index]
            lead = gathered.shape[:-1]
            mask = self.obs_mask.expand(*lead, self.obs_mask.shape[-1])
            return torch.cat([self.ids.expand(*lead, 1), gathered, mask], dim=-1)
        gathered = s[..., self.obs_index]
        return torch.cat([self.ids.expand(*gathered.shape[:-1], 1), gathered], dim=-1)

    def agent_major_observations(self, flat: torch.Tensor) -> torch.Tensor:
        """s [N, 6n+3] -> o [n, N, obs_dim], agent-major so that each agent's slab is contiguous."""
        ids = self.ids.unsqueeze(1).expand(self.n, flat.shape[0], 1)
        if self.local:
            gathered = self.padded(flat)[:, self.obs_index].transpose(0, 1)
            mask = self.obs_mask.unsqueeze(1).expand(self.n, flat.shape[0], self.obs_mask.shape[-1])
            return torch.cat([ids, gathered, mask], dim=-1)
        return torch.cat([ids, flat[:, self.obs_index].transpose(0, 1)], dim=-1)

    def heads_out(self, y: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        """Stacked per-agent outputs y [n, N, k] -> [*, n, k] for the leading dims of s [*, 6n+3]."""
        return y.transpose(0, 1).reshape(*s.shape[:-1], self.n, y.shape[-1])


class DistributedMAPPO(PerAgent):
    """n Tanh-Gaussian actors on [o_i; c_i], run as one batched computation, and a centralised critic.

    Each agent j encodes what it observes, m_j = f_enc(x_j): x_j = [p_j, f_j, g] = o_j[1:10]
    under the ``full`` observation (its own section; o_j would be all of s), x_j = o_j[1:] (its
    section, g, its neighbours and their mask) under ``local``. ``hp.messages``:

    - ``mean_field`` (the paper's): c_i = f_agg(mean_{j != i} m_j), every agent hearing every other;
    - ``neighbours``: a chain, N(i) = {i-1, i+1} within the arm, ``hp.message_rounds`` = r rounds
      c_i^1 = f_agg(mean_{j in N(i)} m_j), c_i^t = f_agg(mean_{j in N(i)} (m_j + c_j^{t-1})), and
      c_i = c_i^r: what section j observes reaches agent i when |i - j| <= r (+ k under ``local``).

    The encoder and the aggregator are shared by all agents (and rounds) and learned end to end
    through the actors' loss. The critic sees s and outputs one value per agent.
    ``messages=False`` (arch ``mappo_nomsg``) fixes c_i at zero: the same actors, whose message
    inputs then carry nothing, the same critic, and no encoder or aggregator.
    """

    def __init__(
        self,
        n_sections: int,
        hp: Hyperparams,
        critic: bool = True,
        messages: bool = True,
        observation: ObservationParams | None = None,
    ) -> None:
        super().__init__(n_sections, observation)
        n = self.n
        self.arch = "mappo" if messages else "mappo_nomsg"
        self.msg_dim = hp.msg_dim
        self.topology = hp.messages
        self.rounds = hp.message_rounds
        if messages:
            encoded = self.obs_dim - 1 if self.local else 9
            self.encoder = mlp(encoded, hp.encoder_hidden, hp.msg_dim, math.sqrt(2), layers=1)
            self.aggregator = mlp(hp.msg_dim, hp.aggregator_hidden, hp.msg_dim, math.sqrt(2), layers=1)
        else:
            self.encoder = self.aggregator = None
        self.actor = mlp(self.obs_dim + hp.msg_dim, hp.actor_hidden, 3, 0.01, stack=1 if hp.shared_actors else n)
        self.log_std = nn.Parameter(torch.full((n, 3), hp.init_log_std))
        self.log_std_bounds = (hp.log_std_min, hp.log_std_max)
        self.critic = mlp(state_dim(n), hp.critic_hidden, n, 1.0) if critic else None
        if self.topology == "neighbours":
            count = torch.tensor([float((i > 0) + (i < n - 1)) for i in range(n)])
            self.register_buffer("chain_weight", (1.0 / count.clamp(min=1.0)).unsqueeze(-1), persistent=False)

    def chain_mean(self, x: torch.Tensor) -> torch.Tensor:
        """x [N, n, d] -> [N, n, d]: row i the mean of rows i-1 and i+1 (those within the arm; 0 for n = 1)."""
        padded = nn.functional.pad(x, (0, 0, 1, 1))
        return (padded[:, :-2] + padded[:, 2:]) * self.chain_weight

    def messages(self, s: torch.Tensor) -> torch.Tensor:
        """s [N, 6n+3] -> c [N, n, msg_dim], from the other agents' encodings m_j of what they observe."""
        if self.encoder is None:
            return s.new_zeros(s.shape[0], self.n, self.msg_dim)
        m = self.encoder(self.observations(s)[..., 1:] if self.local else s[:, self.obs_index[:, :9]])
        if self.topology == "neighbours":
            c = self.aggregator(self.chain_mean(m))
            for _ in range(self.rounds - 1):
                c = self.aggregator(self.chain_mean(m + c))
            return c
        if self.n == 1:
            pooled = torch.zeros_like(m)
        else:
            pooled = (m.sum(dim=-2, keepdim=True) - m) / (self.n - 1)
        return self.aggregator(pooled)

    def mean(self, s: torch.Tensor) -> torch.Tensor:
        """s [*, 6n+3] -> mean of u [*, n, 3]; actor i sees only o_i and c_i."""
        flat = s.reshape(-1, s.shape[-1])
        x = torch.cat([self.agent_major_observations(flat), self.messages(flat).transpose(0, 1)], dim=-1)
        return self.heads_out(self.actor(x), s)

    def value(self, s: torch.Tensor) -> torch.Tensor:
        """s [*, 6n+3] -> one value per agent [*, n]."""
        return self.critic(s)

    def actor_parameters(self) -> list[nn.Parameter]:
        messages = [] if self.encoder is None else [*self.encoder.parameters(), *self.aggregator.parameters()]
        return [*messages, *self.actor.parameters(), self.log_std]


class IndependentPPO(PerAgent):
    """IPPO (de Witt et al. 2020): n Tanh-Gaussian actors and n critics, agent i's on o_i alone.

    No messages and no centralised critic: V_i(o_i) replaces MAPPO's V(s)_i. The actors are
    MAPPO's without the message input (individual, or one shared with ``hp.shared_actors``);
    the critics are always individual, each as wide as MAPPO's one. Under a ``local``
    observation the critics are on the local o_i too: IPPO stays decentralised in training.
    """

    arch = "ippo"

    def __init__(
        self, n_sections: int, hp: Hyperparams, critic: bool = True, observation: ObservationParams | None = None
    ) -> None:
        super().__init__(n_sections, observation)
        n, obs_dim = self.n, self.obs_dim
        self.actor = mlp(obs_dim, hp.actor_hidden, 3, 0.01, stack=1 if hp.shared_actors else n)
        self.log_std = nn.Parameter(torch.full((n, 3), hp.init_log_std))
        self.log_std_bounds = (hp.log_std_min, hp.log_std_max)
        self.critic = mlp(obs_dim, hp.critic_hidden, 1, 1.0, stack=n) if critic else None

    def mean(self, s: torch.Tensor) -> torch.Tensor:
        """s [*, 6n+3] -> mean of u [*, n, 3]; actor i sees only o_i."""
        return self.heads_out(self.actor(self.agent_major_observations(s.reshape(-1, s.shape[-1]))), s)

    def value(self, s: torch.Tensor) -> torch.Tensor:
        """s [*, 6n+3] -> V_i(o_i) [*, n]."""
        values = self.critic(self.agent_major_observations(s.reshape(-1, s.shape[-1])))
        return self.heads_out(values, s).squeeze(-1)

    def actor_parameters(self) -> list[nn.Parameter]:
        return [*self.actor.parameters(), self.log_std]


Agent = CentralisedPPO | DistributedMAPPO | IndependentPPO

ARCH_MODULES = {
    "ppo": CentralisedPPO,
    "mappo": DistributedMAPPO,
    "ippo": IndependentPPO,
    "mappo_nomsg": functools.partial(DistributedMAPPO, messages=False),
}
"""The modules of each value of ``softarm.config.ARCHS`` but its reward variants, which are their base's."""


def build_agent(
    arch: str, n_sections: int, hp: Hyperparams, critic: bool = True, observation: ObservationParams | None = None
) -> Agent:
    """The modules of ``arch`` (of its base arch for a variant of ``ARCH_VARIANTS``); ``critic=False``
    builds the actor side only (execution). ``observation`` (default: the paper's full o_i) is what
    the per-agent actors observe, and IPPO's critics; ``ppo`` sees s whatever it is."""
    arch = base_arch(arch)
    if arch == "ppo":
        return CentralisedPPO(n_sections, hp, critic)
    return ARCH_MODULES[arch](n_sections, hp, critic, observation=observation)
