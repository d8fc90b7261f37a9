"""Observation normalisation, the rollout buffer, and GAE (shared by PPO and MAPPO)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import torch

from softarm.envs.core import ArmBatch
from softarm.rl.distribution import policy_log_std, squash


class RunningNorm:
    """Running mean/variance of the state (parallel update, float64), applied as clip((x - mean) / std, +-10).

    ``enabled=False`` is the identity (the stats are still kept, for checkpoints).
    """

    def __init__(self, dim: int, enabled: bool = True, clip: float = 10.0) -> None:
        self.enabled = enabled
        self.clip = clip
        self.mean = np.zeros(dim)
        self.var = np.ones(dim)
        self.count = 1e-4

    def update(self, x: np.ndarray) -> None:
        """Fold the rows of x [B, dim] into the statistics."""
        batch_mean, batch_var, batch_count = x.mean(axis=0), x.var(axis=0), x.shape[0]
        delta = batch_mean - self.mean
        total = self.count + batch_count
        self.mean = self.mean + delta * batch_count / total
        m2 = self.var * self.count + batch_var * batch_count + delta**2 * self.count * batch_count / total
        self.var = m2 / total
        self.count = total

    def __call__(self, x: np.ndarray) -> torch.Tensor:
        """x [B, dim] float64 -> normalised float32 tensor."""
        if self.enabled:
            x = np.clip((x - self.mean) / np.sqrt(self.var + 1e-8), -self.clip, self.clip)
        return torch.from_numpy(x.astype(np.float32))

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {
            "mean": torch.from_numpy(self.mean.copy()),
            "var": torch.from_numpy(self.var.copy()),
            "count": torch.tensor(self.count, dtype=torch.float64),
        }

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        self.mean = state["mean"].numpy().astype(np.float64)
        self.var = state["var"].numpy().astype(np.float64)
        self.count = float(state["count"])


class Rollout(NamedTuple):
    """T steps of B arms; H heads (1 for PPO, n for MAPPO) of A action dims (3n for PPO, 3 for MAPPO)."""

    obs: torch.Tensor
    """[T, B, 6n+3] normalised state acted on."""
    final_obs: torch.Tensor
    """[T, B, 6n+3] normalised state each step reached (before autoreset), for bootstrapping."""
    u: torch.Tensor
    """[T, B, H, A] pre-tanh actions; the env received f_max * tanh(u)."""
    reward: torch.Tensor
    """[T, B, H] what each head is trained on (:func:`head_rewards`)."""
    terminated: torch.Tensor
    """[T, B] float 1 on success or blow-up (no bootstrap)."""
    done: torch.Tensor
    """[T, B] float 1 when the episode ended (terminated or truncated): GAE does not cross it."""


class EpisodeStats(NamedTuple):
    """Episodes that ended during one rollout (NaN where none did)."""

    mean_return: float
    """Mean undiscounted team-reward return (same reward for both archs, so they compare)."""
    success_rate: float
    episode_length: float
    episodes: int


def head_rewards(reward: np.ndarray, agent_rewards: np.ndarray, heads: int, team: bool) -> np.ndarray:
    """[B, H] the reward of each of ``heads`` heads: the team reward r [B] for every head
    (``team``), or the agents' shaped rewards r_i [B, n], one per head, their mean for one head."""
    if team:
        return np.repeat(reward[:, None], heads, axis=1)
    return agent_rewards.mean(axis=1, keepdims=True) if heads == 1 else agent_rewards


def trains_on_team_reward(agent: torch.nn.Module, reward: str) -> bool:
    """Whether ``agent``'s heads get the team reward under ``train.reward`` (else the shaped r_i):
    under ``paper`` the arch's own (r for PPO, r_i for the per-agent learners)."""
    return agent.team_reward if reward == "paper" else reward == "team"


def collect_rollout(
    env: ArmBatch,
    agent: torch.nn.Module,
    norm: RunningNorm,
    generator: torch.Generator,
    state: np.ndarray,
    episode: dict[str, np.ndarray],
    steps: int,
    reward: str,
) -> tuple[Rollout, np.ndarray, EpisodeStats]:
    """Run ``steps`` control steps of every arm from ``state`` [B, 6n+3] (raw), sampling actions;
    each head is trained on what ``reward`` (``train.reward``) gives it.

    The actor runs in fp32 whatever ``train.precision``: at 32 rows bf16 autocast is slower
    (casts outweigh the matmuls), and the behaviour policy is then exactly the evaluated one.
    ``episode`` holds the running per-arm team return ("return") and is updated in place.
    Returns the rollout, the raw state to continue from, and the episodes that ended.
    """
    f_max = env.task.f_max
    batch = env.num_arms
    heads = agent.heads
    dim = state.shape[1]
    obs = torch.empty(steps, batch, dim)
    final_obs = torch.empty(steps, batch, dim)
    us = torch.empty(steps, batch, heads, 3 * env.n // heads)
    rewards = torch.empty(steps, batch, heads)
    terminated = np.empty((steps, batch), dtype=np.float32)
    done = np.empty((steps, batch), dtype=np.float32)
    returns, lengths, successes = [], [], []
    team = trains_on_team_reward(agent, reward)
    std = torch.exp(policy_log_std(agent).detach())
    x = norm(state)
    with torch.no_grad():
        for t in range(steps):
            obs[t] = x
            mean = agent.mean(x)
            u = mean + std * torch.randn(mean.shape, generator=generator)
            us[t] = u
            result = env.step(squash(u, f_max).reshape(batch, -1).double().numpy())
            if norm.enabled:
                norm.update(result.final_state)
            final_obs[t] = norm(result.final_state)
            x = norm(result.state)
            rewards[t] = torch.from_numpy(head_rewards(result.reward, result.agent_rewards, heads, team))
            terminated[t] = result.terminated
            ended = result.terminated | result.truncated
            done[t] = ended
            episode["return"] += result.reward
            if ended.any():
                returns.extend(episode["return"][ended])
                lengths.extend(result.episode_step[ended])
                successes.extend(result.success[ended])
                episode["return"][ended] = 0.0
    rollout = Rollout(obs, final_obs, us, rewards, torch.from_numpy(terminated), torch.from_numpy(done))
    stats = EpisodeStats(
        mean_return=float(np.mean(returns)) if returns else math.nan,
        success_rate=float(np.mean(successes)) if successes else math.nan,
        episode_length=float(np.mean(lengths)) if lengths else math.nan,
        episodes=len(returns),
    )
    return rollout, result.state, stats


def gae(
    reward: torch.Tensor,
    value: torch.Tensor,
    next_value: torch.Tensor,
    terminated: torch.Tensor,
    done: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimation over [T, B, H] tensors (``terminated``, ``done``: [T, B]).

    ``next_value[t]`` is V of the state step t reached (before autoreset): it is bootstrapped
    unless the episode terminated, so a truncated episode keeps V(final state); the advantage
    recursion stops at every episode end. Returns (advantages, returns = advantages + value).
    """
    keep = (1.0 - terminated).unsqueeze(-1)
    carry = (1.0 - done).unsqueeze(-1)
    delta = reward + gamma * keep * next_value - value
    adv = torch.empty_like(delta)
    last = torch.zeros_like(delta[0])
    for t in range(reward.shape[0] - 1, -1, -1):
        last = delta[t] + gamma * lam * carry[t] * last
        adv[t] = last
    return adv, adv + value
