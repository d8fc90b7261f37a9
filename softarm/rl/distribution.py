"""The policy's distribution, shared by the rollout, the update and the evaluator.

Each head's action is a diagonal Gaussian over pre-tanh actions u [*, H, A] with the modules'
mean (:mod:`softarm.rl.networks`) and a state-independent log-std (:func:`policy_log_std`); the
env receives the forces f_max * tanh(u) (:func:`squash`). PPO's ratio needs only the Gaussian's
log-density (:func:`gaussian_log_prob`), and its entropy bonus starts from the Gaussian's entropy
(:func:`gaussian_entropy`, :func:`entropy_bonus`).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn


def policy_log_std(agent: nn.Module) -> torch.Tensor:
    """The log-std [H, A] the policy acts and learns with: the parameter, clamped to the bounds
    ``train.log_std_min``/``log_std_max`` when any is set (no gradient pushes it past a bound)."""
    low, high = agent.log_std_bounds
    if low == -math.inf and high == math.inf:
        return agent.log_std
    return agent.log_std.clamp(low, high)


def squash(u: torch.Tensor | np.ndarray, f_max: float) -> torch.Tensor | np.ndarray:
    """Forces f_max * tanh(u) [N] of pre-tanh actions ``u``, in ``u``'s kind and precision.

    The learners squash fp32 tensors and the evaluator float64 arrays; each keeps its own tanh,
    so neither the rollouts nor the evaluation rows change by a bit.
    """
    return f_max * (torch.tanh(u) if isinstance(u, torch.Tensor) else np.tanh(u))


def gaussian_log_prob(u: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Log density of the pre-tanh Gaussian summed over each head's action dims: [*, H, A] -> [*, H].

    The tanh correction -sum log(1 - tanh(u)^2) depends on u only, so it cancels in PPO's ratio.
    """
    z = (u - mean) * torch.exp(-log_std)
    return (-0.5 * z * z - log_std - 0.5 * math.log(2 * math.pi)).sum(dim=-1)


def gaussian_entropy(log_std: torch.Tensor) -> torch.Tensor:
    """Entropy of the pre-tanh Gaussian per head (summed over its action dims), averaged over the
    heads of ``log_std`` [H, A]: the logged ``entropy``."""
    return (log_std + 0.5 * (1.0 + math.log(2 * math.pi))).sum(dim=-1).mean()


def entropy_bonus(
    entropy: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor, kind: str, generator: torch.Generator
) -> torch.Tensor:
    """What ``train.entropy`` rewards, from the Gaussian entropy per head averaged over heads,
    the minibatch's means [M, H, A] and the log-std [H, A].

    ``squashed``: H(tanh u) = H(u) + E[sum log(1 - tanh(u)^2)] (change of variables), with one
    reparameterised u = mean + sigma * eps per sample, so the bonus falls as the means saturate
    and its gradient reaches the actor's means as well as the log-std.
    """
    if kind == "gaussian":
        return entropy
    if kind == "per_dim":
        return entropy / log_std.shape[-1]
    u = mean + torch.exp(log_std) * torch.randn(mean.shape, generator=generator)
    log_det = 2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))  # log(1 - tanh(u)^2), stably
    return entropy + log_det.sum(dim=-1).mean()
