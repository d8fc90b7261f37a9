"""Hyperparameters of the learners, as a frozen dataclass.

Defaults are the paper's table (section III.A); ``config.yaml``'s ``train`` section overrides
:class:`Hyperparams` through :func:`softarm.config.from_mapping` (unknown keys are rejected by
name); every numeric field has a sane range, given in its docstring and checked when the
dataclass is built (:class:`softarm.config.Range`). How much a training gets is :mod:`softarm.budgets`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

from softarm.config import ARCH_VARIANTS, MAX_SECTIONS, Range, check_ranges, from_mapping
from softarm.rl.precision import PRECISIONS

ENTROPIES = ("gaussian", "per_dim", "squashed")
MESSAGES = ("mean_field", "neighbours")
"""MAPPO's message topologies (``train.messages``, docs/interpretation.md)."""
REWARDS = ("paper", "team", "shaped")
"""What the learners are trained on (``train.reward``, :func:`softarm.rl.rollout.head_rewards`)."""


@dataclass(frozen=True)
class Hyperparams:
    """PPO/MAPPO hyperparameters (shared by both architectures)."""

    gamma: float = 0.99
    """Discount factor; in [0, 1]."""
    gae_lambda: float = 0.95
    """GAE lambda; in [0, 1]."""
    clip: float = 0.2
    """Clipping range epsilon of the surrogate ratio; in (0, 10]."""
    ent_coef: float = 0.01
    """Weight of the entropy bonus (what it rewards: ``entropy``); in [0, 1000]."""
    entropy: str = "gaussian"
    """What the entropy bonus rewards, per head and averaged over heads: ``gaussian``, the entropy
    of the pre-tanh Gaussian (summed over the head's action dimensions: 3n for PPO, 3 per MAPPO
    agent); ``per_dim``, the same divided by the head's action dimensions, so that both
    architectures weigh a dimension's noise alike; ``squashed``, a one-sample estimate of the
    entropy of the tanh-squashed policy, which falls as the actions saturate."""
    vf_coef: float = 0.5
    """Weight of the value loss (mean squared error to the GAE returns); in [0, 1000]."""
    max_grad_norm: float = 0.5
    """Gradient-norm clip, applied to the actor's and the critic's parameters separately; in (0, 1e6]."""
    actor_lr: float = 3.0e-4
    """Adam learning rate of the actor(s), encoder and aggregator; in (0, 1]."""
    critic_lr: float = 1.0e-3
    """Adam learning rate of the critic; in (0, 1]."""
    epochs: int = 5
    """Passes over each rollout; in 1..1000."""
    minibatch_size: int = 8192
    """Env steps per minibatch (capped at the rollout size; one sample holds all n agents); in 1..10000000."""
    actor_hidden: int = 128
    """Width of the actor's two hidden Tanh layers; in 1..4096."""
    critic_hidden: int = 256
    """Width of the critic's two hidden Tanh layers; in 1..4096."""
    msg_dim: int = 16
    """MAPPO message width d_msg (encoder output, aggregator input and output); in 1..1024."""
    encoder_hidden: int = 64
    """MAPPO encoder 9 -> encoder_hidden -> msg_dim; in 1..4096."""
    aggregator_hidden: int = 32
    """MAPPO aggregator msg_dim -> aggregator_hidden -> msg_dim; in 1..4096."""
    shared_actors: bool = False
    """MAPPO: one actor shared by all agents (told apart by id_i) instead of n individual ones."""
    messages: str = "mean_field"
    """MAPPO's message topology (read by ``mappo`` only): ``mean_field``, the paper's
    c_i = f_agg(mean_{j != i} f_enc(x_j)), every agent hearing every other; ``neighbours``, a
    chain: agent i hears only i-1 and i+1, over ``message_rounds`` rounds, so that information
    travels that many sections per control step (docs/interpretation.md)."""
    message_rounds: int = 1
    """Rounds of message passing per control step with ``messages: neighbours``; in 1..11
    (MAX_SECTIONS - 1: more reach no farther); ``mean_field`` is one round."""
    reward: str = "paper"
    """What each learner's heads are trained on (r and r_i: :func:`softarm.envs.reward.rewards`):
    ``paper``, the paper's, PPO on the team reward r and agent i of a per-agent learner on its
    shaped r_i; ``team``, r for every head (each agent gets r); ``shaped``, the agents' shaped
    rewards for every learner (PPO on mean_i r_i, agent i on r_i). ``team`` and ``shaped`` train
    PPO and MAPPO on the same reward, so that their comparison isolates the architecture
    (docs/interpretation.md)."""
    init_log_std: float = -0.5
    """Initial log standard deviation of the pre-tanh Gaussian (not given by the paper); in [-20, 20]."""
    log_std_min: float = -math.inf
    """The policy acts with the log-std parameter clamped to [log_std_min, log_std_max]; -inf (no
    bound, the default) or in [-20, 20]."""
    log_std_max: float = math.inf
    """Upper bound of the log-std the policy acts with (unbounded by default); inf or in [-20, 20]."""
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

    RANGES: ClassVar[dict[str, Range]] = {
        "gamma": Range(0, 1),
        "gae_lambda": Range(0, 1),
        "clip": Range(0, 10, open_low=True),
        "ent_coef": Range(0, 1000),
        "vf_coef": Range(0, 1000),
        "max_grad_norm": Range(0, 1e6, open_low=True),
        "actor_lr": Range(0, 1, open_low=True),
        "critic_lr": Range(0, 1, open_low=True),
        "epochs": Range(1, 1000),
        "minibatch_size": Range(1, 10_000_000),
        "actor_hidden": Range(1, 4096),
        "critic_hidden": Range(1, 4096),
        "msg_dim": Range(1, 1024),
        "encoder_hidden": Range(1, 4096),
        "aggregator_hidden": Range(1, 4096),
        "init_log_std": Range(-20, 20),
        "log_std_min": Range(-20, 20, unbounded=True),
        "log_std_max": Range(-20, 20, unbounded=True),
        "message_rounds": Range(1, MAX_SECTIONS - 1),
    }

    def __post_init__(self) -> None:
        check_ranges(self, "train")
        if self.precision not in PRECISIONS:
            raise ValueError(f"train.precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        if self.entropy not in ENTROPIES:
            raise ValueError(f"train.entropy must be one of {', '.join(ENTROPIES)}, got {self.entropy!r}")
        if self.reward not in REWARDS:
            raise ValueError(f"train.reward must be one of {', '.join(REWARDS)}, got {self.reward!r}")
        if self.messages not in MESSAGES:
            raise ValueError(f"train.messages must be one of {', '.join(MESSAGES)}, got {self.messages!r}")
        if self.messages == "mean_field" and self.message_rounds != 1:
            raise ValueError(
                "train.message_rounds applies to train.messages: neighbours (mean_field is one round), "
                f"got {self.message_rounds}"
            )
        if not self.log_std_min < self.log_std_max:
            raise ValueError(
                f"train.log_std_min ({self.log_std_min!r}) must be below train.log_std_max ({self.log_std_max!r})"
            )


def resolve_hparams(config: dict[str, Any]) -> Hyperparams:
    """The :class:`Hyperparams` of a loaded config mapping (its ``train`` section)."""
    return from_mapping(Hyperparams, config.get("train"), prefix="train")


def arch_hparams(arch: str, hp: Hyperparams) -> Hyperparams:
    """``hp`` with the settings ``arch`` trains with where it is one of ``ARCH_VARIANTS`` (as is
    otherwise). A config that sets one of them otherwise than its default is refused (ValueError
    naming it): the grid's ``train`` section holds for the other archs, the variant fixes its own."""
    if arch not in ARCH_VARIANTS:
        return hp
    base, settings = ARCH_VARIANTS[arch]
    defaults = {f.name: f.default for f in fields(Hyperparams)}
    for key, value in settings.items():
        if getattr(hp, key) not in (value, defaults[key]):
            raise ValueError(
                f"train.{key} is {getattr(hp, key)!r}, but arch {arch} is {base} with train.{key} {value!r}"
            )
    return replace(hp, **settings)
