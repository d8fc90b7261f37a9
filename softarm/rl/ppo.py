"""The clipped-surrogate update, written once for both architectures (H heads, see networks)."""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import nn

from softarm.rl.distribution import entropy_bonus, gaussian_entropy, gaussian_log_prob, policy_log_std
from softarm.rl.hparams import Hyperparams
from softarm.rl.precision import forward_precision
from softarm.rl.rollout import Rollout, gae


class Batch(NamedTuple):
    """A rollout flattened to N = T * B samples, ready for minibatches (H heads, A action dims)."""

    obs: torch.Tensor
    """[N, 6n+3] normalised state."""
    u: torch.Tensor
    """[N, H, A] pre-tanh actions taken."""
    log_prob: torch.Tensor
    """[N, H] their log-probability under the rollout policy."""
    advantage: torch.Tensor
    """[N, H] GAE advantages."""
    returns: torch.Tensor
    """[N, H] value targets (advantage + value)."""
    value: torch.Tensor
    """[N, H] values under the rollout critic."""


class UpdateStats(NamedTuple):
    """Means over the minibatches of the last epoch (entropy, losses, KL, clip fraction)."""

    entropy: float
    policy_loss: float
    value_loss: float
    approx_kl: float
    clip_fraction: float
    explained_variance: float


def make_batch(agent: nn.Module, rollout: Rollout, hp: Hyperparams) -> Batch:
    """Values, log-probabilities and GAE for a rollout, flattened over (T, B).

    The log-probabilities of the actions taken are recomputed here, on the whole rollout at the
    update's precision, so the first epoch's ratio is 1 up to row-order effects: with
    ``precision=bf16`` the rollout's fp32 means differ from the update's bf16 ones by rounding.
    """
    # Where an episode goes on, the state step t reached is the one step t+1 acts on
    # (final_obs[t] == obs[t+1]), so only episode ends and the last step need their own V.
    ends = rollout.done.bool()
    ends[-1] = True
    with torch.no_grad(), forward_precision(hp.precision):
        value = agent.value(rollout.obs).float()
        next_value = torch.cat([value[1:], value[-1:]])
        next_value[ends] = agent.value(rollout.final_obs[ends]).float()
        mean = agent.mean(rollout.obs).float()
    log_prob = gaussian_log_prob(rollout.u, mean, policy_log_std(agent).detach())
    adv, returns = gae(rollout.reward, value, next_value, rollout.terminated, rollout.done, hp.gamma, hp.gae_lambda)
    flat = lambda x: x.reshape(-1, *x.shape[2:])  # noqa: E731
    return Batch(flat(rollout.obs), flat(rollout.u), flat(log_prob), flat(adv), flat(returns), flat(value))


def make_optimizer(agent: nn.Module, hp: Hyperparams) -> torch.optim.Adam:
    """One Adam with two parameter groups: actor side (actor_lr) and critic (critic_lr)."""
    return torch.optim.Adam(
        [
            {"params": agent.actor_parameters(), "lr": hp.actor_lr},
            {"params": list(agent.critic.parameters()), "lr": hp.critic_lr},
        ],
        eps=1e-5,
    )


def ppo_update(
    agent: nn.Module, optimizer: torch.optim.Optimizer, batch: Batch, hp: Hyperparams, generator: torch.Generator
) -> UpdateStats:
    """``hp.epochs`` passes of shuffled minibatches of the clipped surrogate, entropy bonus and value loss.

    Each head has its own ratio and advantage (MAPPO: per agent); the losses average over heads.
    """
    size = batch.obs.shape[0]
    minibatch = min(hp.minibatch_size, size)
    actor_params = agent.actor_parameters()
    critic_params = list(agent.critic.parameters())
    for _ in range(hp.epochs):
        order = torch.randperm(size, generator=generator)
        sums = torch.zeros(5, dtype=torch.float64)
        chunks = 0
        for start in range(0, size, minibatch):
            idx = order[start : start + minibatch]
            obs = batch.obs[idx]
            with forward_precision(hp.precision):
                mean, value = agent.mean(obs).float(), agent.value(obs).float()
            log_std = policy_log_std(agent)
            log_prob = gaussian_log_prob(batch.u[idx], mean, log_std)
            log_ratio = log_prob - batch.log_prob[idx]
            ratio = torch.exp(log_ratio)
            adv = batch.advantage[idx]
            if hp.norm_adv:
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            policy_loss = -torch.min(ratio * adv, torch.clamp(ratio, 1 - hp.clip, 1 + hp.clip) * adv).mean()
            value_loss = (value - batch.returns[idx]).pow(2).mean()
            entropy = gaussian_entropy(log_std)
            bonus = entropy_bonus(entropy, mean, log_std, hp.entropy, generator)
            loss = policy_loss - hp.ent_coef * bonus + hp.vf_coef * value_loss
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(actor_params, hp.max_grad_norm)
            nn.utils.clip_grad_norm_(critic_params, hp.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                approx_kl = ((ratio - 1.0) - log_ratio).mean()
                clipped = ((ratio - 1.0).abs() > hp.clip).float().mean()
                sums += torch.stack([entropy, policy_loss, value_loss, approx_kl, clipped]).double()
            chunks += 1
    means = (sums / chunks).tolist()
    var_returns = batch.returns.var()
    explained = 1.0 - (batch.returns - batch.value).var() / var_returns
    return UpdateStats(*means, explained_variance=float(explained) if var_returns > 0 else math.nan)
