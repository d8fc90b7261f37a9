"""Controllers: the one interface the evaluator, the renderer and the benchmarks run, the two
baselines that need no learning, and the factory that builds any of them from a :class:`PolicySpec`.

A controller maps global states s [B, 6n+3] and per-row noise to joint actions [B, 3n] (N). Its
``noise`` says which noise it takes (:mod:`softarm.streams`): the runner draws it from
the per-episode streams, so a controller holds no random state and episode i of a cell is the
same whatever the batch or the shard. Trained controllers are in :mod:`softarm.evaluation.trained`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from softarm.config import BASELINES, EnvConfig
from softarm.envs.core import forcing_nodes
from softarm.envs.observations import split_state
from softarm.streams import NoiseKind


class Controller(Protocol):
    arch: str
    """The lake's ``arch`` label: a learner of ``ARCHS`` (trained) or a baseline of ``BASELINES``."""
    n_sections: int
    env_config: EnvConfig
    """The env the controller acts in."""
    noise: NoiseKind | None
    """The noise ``act`` takes per row; None: a deterministic controller."""

    def act(self, state: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """Actions [B, 3n] (N) for states [B, 6n+3] and noise [B, 3n] (None when ``noise`` is None)."""


class RandomPolicy:
    """Each force component uniform in [-f_max, f_max], independently at every step."""

    arch = "random"
    noise: NoiseKind = "uniform"

    def __init__(self, n_sections: int, config: EnvConfig | None = None) -> None:
        self.n_sections = n_sections
        self.env_config = config or EnvConfig()
        self.f_max = self.env_config.task.f_max

    def act(self, state: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        return self.f_max * (2.0 * noise - 1.0)


class ScriptedPolicy:
    """Proportional feedback of every forcing point toward a reference shape that ends at g.

    The reference displaces node k of the rest rod of N elements by (k / N)^2 * (g - rest tip): a
    cantilever-like shape whose tip is the target. f_i = clip(gain * (p_ref_i - p_i), f_max).
    It uses only the state s, like any policy, and takes no noise: g is read from each row of the
    state, so the reference is that of each episode's own target, and follows a moving one.
    """

    arch = "scripted"
    noise = None

    def __init__(self, n_sections: int, config: EnvConfig | None = None, gain: float = 200.0) -> None:
        config = config or EnvConfig()
        self.n_sections = n_sections
        self.env_config = config
        self.f_max = config.task.f_max
        self.gain = gain
        elements = config.physics.n_elements
        nodes = forcing_nodes(n_sections, elements)
        length = config.physics.length
        self._rest = np.stack([nodes * length / elements, np.zeros(n_sections), np.zeros(n_sections)], axis=1)
        self._rest_tip = np.array([length, 0.0, 0.0])
        self._shape = (nodes / elements) ** 2
        self.reference = self.reference_for(np.asarray(config.task.target))
        """[n, 3] the reference shape of the fixed target (``task.target``)."""

    def reference_for(self, target: np.ndarray) -> np.ndarray:
        """[..., n, 3] reference shapes of targets [..., 3]."""
        return self._rest + self._shape[:, None] * (target[..., None, :] - self._rest_tip)

    def act(self, state: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        p, _, g = split_state(state, self.n_sections)
        forces = np.clip(self.gain * (self.reference_for(g) - p), -self.f_max, self.f_max)
        return forces.reshape(state.shape[0], -1)


@dataclass(frozen=True)
class PolicySpec:
    """Which controller to build. The fields are the flags of ``softarm evaluate`` and ``softarm
    render``, and :func:`make_policy` names those flags in its errors."""

    checkpoint: Path | None = None
    """A trained policy file (exclusive with ``policy``)."""
    policy: str | None = None
    """A baseline of ``BASELINES`` (exclusive with ``checkpoint``)."""
    n: int | None = None
    """Sections: required for a baseline; for a checkpoint, the n it must have."""
    arch: str | None = None
    """For a checkpoint, the arch it must have; for a baseline, its own name."""
    deterministic: bool = False
    """Mean actions instead of sampled ones (meaningless for the random policy)."""
    env_config: EnvConfig | None = None
    """The env to act in; None: a checkpoint's own, the defaults for a baseline."""


def make_policy(spec: PolicySpec) -> Controller:
    """The controller of ``spec``; ValueError (FileNotFoundError for a missing checkpoint) naming the flag."""
    if (spec.checkpoint is None) == (spec.policy is None):
        raise ValueError("give exactly one of --checkpoint and --policy")
    if spec.checkpoint is not None:
        from softarm.evaluation.trained import load_policy

        return load_policy(
            spec.checkpoint, spec.deterministic, arch=spec.arch, n_sections=spec.n, env_config=spec.env_config
        )
    if spec.policy not in BASELINES:
        raise ValueError(f"--policy must be one of {', '.join(BASELINES)}; got {spec.policy!r}")
    if spec.n is None:
        raise ValueError("--policy needs --n")
    if spec.arch is not None and spec.arch != spec.policy:
        raise ValueError(f"--arch {spec.arch!r} does not match --policy {spec.policy!r}")
    if spec.policy == "scripted":
        return ScriptedPolicy(spec.n, spec.env_config)
    if spec.deterministic:
        raise ValueError("--deterministic has no meaning for the random policy")
    return RandomPolicy(spec.n, spec.env_config)
