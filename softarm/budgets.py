"""How much a run of the study gets: the budget presets ``smoke``, ``default`` and ``paper``, defined once.

A preset has a training part (:class:`TrainBudget`: one (arch, n, seed) training) and an
evaluation part (:class:`EvalBudget`). ``config.yaml``'s ``budgets.<name>.train`` and
``budgets.<name>.evaluate`` override single fields (through :func:`softarm.config.from_mapping`:
unknown keys and bad values are rejected by name, each field's range is in its docstring); the
trainer, the evaluation commands' defaults and the workflow's job parameters and run-time requests all read the preset
:func:`resolve_preset` gives, so no number of a preset is written anywhere else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from softarm.config import Range, check_ranges, from_mapping

TRAIN_SECONDS_PER_ENV_STEP = 0.012
"""Wall time a cluster job is granted per training env step: 13x the slowest measured here (MAPPO,
n = 12, fp32: 1.81 s per update of 2016 steps on a slow 2-core machine, README's benchmarks)."""
TRAIN_STARTUP_MINUTES = 15
"""Wall time a training job is granted besides its steps (start-up, imports, a slow file system)."""
MAX_COUNT = 10_000_000
"""Largest updates, episodes or period of a budget: 1000x the paper's."""


@dataclass(frozen=True)
class TrainBudget:
    """How much training one (arch, n, seed) run gets."""

    updates: int
    """PPO updates (one rollout each); the last one is checkpointed; in 1..10000000 (MAX_COUNT)."""
    rollout_steps: int
    """Env steps per update, in total over the vector of arms (rounded up to a multiple of num_arms);
    in 1..1000000 (the rollout is held in memory)."""
    num_arms: int
    """Arms simulated side by side in one PyElastica block; in 1..4096."""
    checkpoint_every: int
    """A checkpoint every this many updates (and at the last one); in 1..10000000 (MAX_COUNT)."""

    RANGES: ClassVar[dict[str, Range]] = {
        "updates": Range(1, MAX_COUNT),
        "rollout_steps": Range(1, 1_000_000),
        "num_arms": Range(1, 4096),
        "checkpoint_every": Range(1, MAX_COUNT),
    }

    def __post_init__(self) -> None:
        check_ranges(self, "budget")

    @property
    def steps_per_arm(self) -> int:
        """Rollout length T of each arm per update."""
        return -(-self.rollout_steps // self.num_arms)

    @property
    def env_steps(self) -> int:
        """Env steps of the whole training (all arms, all updates)."""
        return self.updates * self.steps_per_arm * self.num_arms

    @property
    def runtime_minutes(self) -> int:
        """Wall-clock minutes a cluster job of this training asks for (the workflow's ``runtime``)."""
        return TRAIN_STARTUP_MINUTES + math.ceil(self.env_steps * TRAIN_SECONDS_PER_ENV_STEP / 60)


@dataclass(frozen=True)
class EvalBudget:
    """How many episodes the evaluations of a study get, per cell and scenario."""

    episodes: int
    """Episodes of each learned cell's final checkpoint (paper: 10000); in 1..10000000 (MAX_COUNT)."""
    baseline_episodes: int
    """Episodes of each baseline cell, random and scripted (paper: 1000; docs/interpretation.md gives the
    success CI this buys); in 1..10000000 (MAX_COUNT)."""
    curve_episodes: int
    """Episodes per checkpoint for the learning curves; in 1..10000000 (MAX_COUNT)."""
    curve_every: int
    """The learning curves evaluate the checkpoints whose update is a multiple of this (and the
    last): every checkpoint when it divides the training's checkpoint_every; in 1..10000000 (MAX_COUNT)."""
    step_episodes: int
    """Episodes per final evaluation whose steps are recorded (the snapshots); in 1..100000 (a
    row per step each)."""

    RANGES: ClassVar[dict[str, Range]] = {
        "episodes": Range(1, MAX_COUNT),
        "baseline_episodes": Range(1, MAX_COUNT),
        "curve_episodes": Range(1, MAX_COUNT),
        "curve_every": Range(1, MAX_COUNT),
        "step_episodes": Range(1, 100_000),
    }

    def __post_init__(self) -> None:
        check_ranges(self, "evaluate")


@dataclass(frozen=True)
class Preset:
    """One budget preset: its training and its evaluations."""

    train: TrainBudget
    evaluate: EvalBudget


PRESETS = {
    "smoke": Preset(
        TrainBudget(updates=3, rollout_steps=512, num_arms=8, checkpoint_every=2),
        EvalBudget(episodes=16, baseline_episodes=16, curve_episodes=8, curve_every=2, step_episodes=2),
    ),
    # One machine: 300 updates reach 100 % success at n = 2 and 8 (docs/interpretation.md)
    # in ~1/33 of the paper's steps; a checkpoint every 25 updates gives the sample-efficiency
    # curves 12 points.
    "default": Preset(
        TrainBudget(updates=300, rollout_steps=2000, num_arms=32, checkpoint_every=25),
        EvalBudget(episodes=1000, baseline_episodes=1000, curve_episodes=100, curve_every=25, step_episodes=20),
    ),
    "paper": Preset(
        TrainBudget(updates=10_000, rollout_steps=2000, num_arms=32, checkpoint_every=200),
        EvalBudget(episodes=10_000, baseline_episodes=1000, curve_episodes=100, curve_every=200, step_episodes=20),
    ),
}
"""The presets; ``config.yaml``'s ``budgets.<name>.train`` / ``.evaluate`` override their fields."""

DEFAULT_PRESET = "default"
"""The preset of a command given neither a budget nor a config that names one."""


def _section(value: Any, key: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ValueError(f"{key} must be a mapping")
    return value


def resolve_preset(config: dict[str, Any], name: str) -> Preset:
    """Preset ``name`` with the overrides in ``config['budgets'][name]`` (ValueError naming the key)."""
    if name not in PRESETS:
        raise ValueError(f"budget must be one of {', '.join(PRESETS)}; got {name!r}")
    overrides = _section(_section(config.get("budgets"), "budgets").get(name), f"budgets.{name}")
    unknown = sorted(set(overrides) - {"train", "evaluate"})
    if unknown:
        raise ValueError(f"unknown key budgets.{name}.{unknown[0]} (allowed: evaluate, train)")
    preset = PRESETS[name]
    parts = {}
    for part in ("train", "evaluate"):
        values = _section(overrides.get(part), f"budgets.{name}.{part}")
        default = getattr(preset, part)
        parts[part] = from_mapping(type(default), {**default.__dict__, **values}, prefix=f"budgets.{name}.{part}")
    return Preset(**parts)
