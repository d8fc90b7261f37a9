"""Hyperparameters of the learners, as a frozen dataclass.

Defaults are the paper's table (section III.A); ``config.yaml``'s ``train`` section overrides
:class:`Hyperparams` through :func:`softarm.config.from_mapping` (unknown keys are rejected by
name). How much a training gets is :mod:`softarm.budgets`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from softarm.config import from_mapping
from softarm.rl.precision import PRECISIONS

ENTROPIES = ("gaussian", "per_dim", "squashed")


@dataclass(frozen=True)
class Hyperparams:
    """PPO/MAPPO hyperparameters (shared by both architectures)."""

    gamma: float = 0.99
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    clip: float = 0.2
    """Clipping range epsilon of the surrogate ratio."""
    ent_coef: float = 0.01
    """Weight of the entropy bonus (what it rewards: ``entropy``)."""
    entropy: str = "gaussian"
    """What the entropy bonus rewards, per head and averaged over heads: ``gaussian``, the entropy
    of the pre-tanh Gaussian (summed over the head's action dimensions: 3n for PPO, 3 per MAPPO
    agent); ``per_dim``, the same divided by the head's action dimensions, so that both
    architectures weigh a dimension's noise alike; ``squashed``, a one-sample estimate of the
    entropy of the tanh-squashed policy, which falls as the actions saturate."""
    vf_coef: float = 0.5
    """Weight of the value loss (mean squared error to the GAE returns)."""
    max_grad_norm: float = 0.5
    """Gradient-norm clip, applied to the actor's and the critic's parameters separately."""
    actor_lr: float = 3.0e-4
    """Adam learning rate of the actor(s), encoder and aggregator."""
    critic_lr: float = 1.0e-3
    """Adam learning rate of the critic."""
    epochs: int = 5
    """Passes over each rollout."""
    minibatch_size: int = 8192
    """Env steps per minibatch (capped at the rollout size; one sample holds all n agents)."""
    actor_hidden: int = 128
    """Width of the actor's two hidden Tanh layers."""
    critic_hidden: int = 256
    """Width of the critic's two hidden Tanh layers."""
    msg_dim: int = 16
    """MAPPO message width d_msg (encoder output, aggregator input and output)."""
    encoder_hidden: int = 64
    """MAPPO encoder 9 -> encoder_hidden -> msg_dim."""
    aggregator_hidden: int = 32
    """MAPPO aggregator msg_dim -> aggregator_hidden -> msg_dim."""
    shared_actors: bool = False
    """MAPPO: one actor shared by all agents (told apart by id_i) instead of n individual ones."""
    init_log_std: float = -0.5
    """Initial log standard deviation of the pre-tanh Gaussian (not given by the paper)."""
    log_std_min: float = -math.inf
    """The policy acts with the log-std parameter clamped to [log_std_min, log_std_max]."""
    log_std_max: float = math.inf
    """Upper bound of the log-std the policy acts with (unbounded by default)."""
    normalize_obs: bool = True
    """Running mean/variance normalisation of the state (not given by the paper)."""
    norm_adv: bool = True
    """Normalise advantages per minibatch (standard PPO practice)."""
    stagger_arms: bool = False
    """Cut each training arm's first episode at a random length (uniform in 1..horizon, from the
    run's seed), so that the arms' episodes are out of phase from the first update instead of
    starting, and truncating, in lockstep (docs/interpretation.md)."""
    precision: str = "fp32"
    """Networks' forward passes in the update: fp32; bf16 autocast (fp32 master weights, optimiser,
    log-probabilities, losses and GAE; docs/interpretation.md); or auto, bf16 only where the CPU
    has native bf16 kernels (:mod:`softarm.rl.precision`)."""

    def __post_init__(self) -> None:
        for name in ("gamma", "gae_lambda"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"train.{name} must be in [0, 1], got {value!r}")
        for name in ("clip", "actor_lr", "critic_lr", "max_grad_norm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"train.{name} must be a finite number > 0, got {value!r}")
        for name in ("ent_coef", "vf_coef"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"train.{name} must be a finite number >= 0, got {getattr(self, name)!r}")
        for name in (
            "epochs",
            "minibatch_size",
            "actor_hidden",
            "critic_hidden",
            "msg_dim",
            "encoder_hidden",
            "aggregator_hidden",
        ):
            if getattr(self, name) < 1:
                raise ValueError(f"train.{name} must be an integer >= 1, got {getattr(self, name)!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"train.precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        if not math.isfinite(self.init_log_std):
            raise ValueError(f"train.init_log_std must be finite, got {self.init_log_std!r}")
        if self.entropy not in ENTROPIES:
            raise ValueError(f"train.entropy must be one of {', '.join(ENTROPIES)}, got {self.entropy!r}")
        if not self.log_std_min < self.log_std_max:
            raise ValueError(
                f"train.log_std_min ({self.log_std_min!r}) must be below train.log_std_max ({self.log_std_max!r})"
            )


def resolve_hparams(config: dict[str, Any]) -> Hyperparams:
    """The :class:`Hyperparams` of a loaded config mapping (its ``train`` section)."""
    return from_mapping(Hyperparams, config.get("train"), prefix="train")
