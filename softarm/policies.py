"""Policies that need no learning: the random and scripted baselines.

A policy maps the global state s [B, 6n+3] to joint actions [B, 3n] (N); the evaluator runs
these exactly like a trained controller.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from softarm.config import EnvConfig
from softarm.envs.core import forcing_nodes, split_state
from softarm.config import N_ELEMENTS


class Policy(Protocol):
    n_sections: int

    def act(self, state: np.ndarray) -> np.ndarray:
        """Joint actions [B, 3n] for states [B, 6n+3]."""


class RandomPolicy:
    """Each force component uniform in [-f_max, f_max], independently at every step."""

    def __init__(self, n_sections: int, config: EnvConfig | None = None, seed: int = 0) -> None:
        self.n_sections = n_sections
        self.f_max = (config or EnvConfig()).task.f_max
        self.rng = np.random.default_rng(seed)

    def act(self, state: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-self.f_max, self.f_max, size=(state.shape[0], 3 * self.n_sections))


class ScriptedPolicy:
    """Proportional feedback of every forcing point toward a reference shape that ends at g.

    The reference displaces node k of the rest rod by (k / 12)^2 * (g - rest tip): a
    cantilever-like shape whose tip is the target. f_i = clip(gain * (p_ref_i - p_i), f_max).
    It uses only the state s, like any policy.
    """

    def __init__(self, n_sections: int, config: EnvConfig | None = None, gain: float = 200.0) -> None:
        config = config or EnvConfig()
        self.n_sections = n_sections
        self.f_max = config.task.f_max
        self.gain = gain
        nodes = forcing_nodes(n_sections)
        length = config.physics.length
        rest = np.stack([nodes * length / N_ELEMENTS, np.zeros(n_sections), np.zeros(n_sections)], axis=1)
        target = np.asarray(config.task.target)
        shape = (nodes / N_ELEMENTS) ** 2
        self.reference = rest + shape[:, None] * (target - np.array([length, 0.0, 0.0]))

    def act(self, state: np.ndarray) -> np.ndarray:
        p, _, _ = split_state(state, self.n_sections)
        forces = np.clip(self.gain * (self.reference - p), -self.f_max, self.f_max)
        return forces.reshape(state.shape[0], -1)
