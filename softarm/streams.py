"""Counter-based random streams: a row's draws depend on (seed, episode, step) only.

The evaluation's action noise and the task family's per-episode draws (targets, pushes, failures)
both read them, so this module sits below softarm.envs and softarm.evaluation.

At an episode's start ``SeedSequence(seed, spawn_key=(i,))`` gives a 128-bit key; the noise of
control step t, component k is a splitmix64 hash of (key, t, k). No state is shared between rows,
so neither the batch size nor the sharding of the episode range changes any row's noise.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.special import ndtri

NoiseKind = Literal["uniform", "normal"]
"""The noise a controller takes: uniforms in (0, 1) or standard normals."""

# splitmix64 constants (Steele, Lea and Flood 2014).
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser, elementwise on uint64 arrays (wrapping arithmetic)."""
    x = (x ^ (x >> np.uint64(30))) * _M1
    x = (x ^ (x >> np.uint64(27))) * _M2
    return x ^ (x >> np.uint64(31))


def episode_keys(seed: int, episodes: np.ndarray) -> np.ndarray:
    """[E, 2] uint64 noise keys of episode indices ``episodes`` under ``seed``."""
    return np.stack(
        [np.random.SeedSequence(seed, spawn_key=(int(i),)).generate_state(2, np.uint64) for i in episodes]
    ).reshape(-1, 2)


def counter_uniform(keys: np.ndarray, steps: np.ndarray, dim: int) -> np.ndarray:
    """[B, dim] uniforms in (0, 1) for rows with ``keys`` [B, 2] at control steps ``steps`` [B]."""
    h = _mix(keys[:, 0] ^ _mix(keys[:, 1] + _GOLDEN * (steps.astype(np.uint64) + np.uint64(1))))
    bits = _mix(h[:, None] + _GOLDEN * np.arange(1, dim + 1, dtype=np.uint64)[None, :])
    return ((bits >> np.uint64(11)).astype(np.float64) + 0.5) / float(1 << 53)


def counter_normal(keys: np.ndarray, steps: np.ndarray, dim: int) -> np.ndarray:
    """[B, dim] standard normals (inverse CDF of :func:`counter_uniform`)."""
    return ndtri(counter_uniform(keys, steps, dim))


def draw(kind: NoiseKind | None, keys: np.ndarray, steps: np.ndarray, dim: int) -> np.ndarray | None:
    """[B, dim] noise of ``kind`` for rows with ``keys`` [B, 2] at ``steps`` [B]; None for a noise-free controller."""
    if kind is None:
        return None
    return {"uniform": counter_uniform, "normal": counter_normal}[kind](keys, steps, dim)
