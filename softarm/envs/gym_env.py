"""Gymnasium adapters over :class:`softarm.envs.core.ArmBatch`.

``SoftArmEnv`` is one arm (``gymnasium.make("SoftArm-v0", ...)``); ``SoftArmVectorEnv`` is B
arms in one PyElastica block (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``).
Both use the global state s [6n+3] as observation and the joint force [3n] (N) as action.
"""

from __future__ import annotations

import functools
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from softarm.config import EnvConfig
from softarm.envs.core import ArmBatch, StepResult
from softarm.envs.task import TaskStream


def _spaces(batch: ArmBatch) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    f_max = batch.task.f_max
    observation = gym.spaces.Box(-np.inf, np.inf, shape=(batch.state_dim,), dtype=np.float64)
    action = gym.spaces.Box(-f_max, f_max, shape=(batch.action_dim,), dtype=np.float64)
    return observation, action


def _info(batch: ArmBatch, result: StepResult | None) -> dict[str, np.ndarray]:
    """Per-arm info arrays: tip distance, success, unstable, episode step, scenario events."""
    num = batch.num_arms
    if result is None:
        info = {
            "tip_distance": batch.tip_distance,
            "is_success": np.zeros(num, dtype=bool),
            "unstable": np.zeros(num, dtype=bool),
            "episode_step": np.zeros(num, dtype=np.int64),
        }
    else:
        info = {
            "tip_distance": result.tip_distance,
            "is_success": result.success,
            "unstable": result.unstable,
            "episode_step": result.episode_step,
            "agent_rewards": result.agent_rewards,
            "action_norm": result.action_norm,
        }
    if batch.scenario == "disturbance":
        info["disturbance_step"] = batch.tasks.push_step.copy()
    if batch.scenario == "actuator_failure":
        info["failed_actuator"] = batch.tasks.failed_actuator.copy()
        info["failure_step"] = batch.tasks.failure_step.copy()
    if batch.draws:
        info["target"] = batch.tasks.target.copy()
    return info


class SoftArmEnv(gym.Env):
    """One soft arm reaching a target (the paper's environment; the task family of ``config``)."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        n_sections: int = 8,
        scenario: str = "nominal",
        config: EnvConfig | None = None,
        backend: str = "block",
    ) -> None:
        self.batch = ArmBatch(n_sections, 1, scenario, config, autoreset=False, backend=backend)
        self.observation_space, self.action_space = _spaces(self.batch)
        self.n_sections = self.batch.n
        self.scenario = scenario

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new episode; ``seed`` restarts the episodes' task stream (targets, starts, pushes,
        failures where the config draws them: :mod:`softarm.envs.task`) at that seed."""
        super().reset(seed=seed)
        if seed is not None and self.batch.draws:
            self.batch.task_stream = TaskStream(seed)
        state = self.batch.reset()
        return state[0], {k: v[0] for k, v in _info(self.batch, None).items()}

    def step(self, action: np.ndarray):
        result = self.batch.step(np.asarray(action, dtype=np.float64).reshape(1, -1))
        info = {k: v[0] for k, v in _info(self.batch, result).items()}
        return (
            result.state[0],
            float(result.reward[0]),
            bool(result.terminated[0]),
            bool(result.truncated[0]),
            info,
        )


class SoftArmVectorEnv(VectorEnv):
    """B soft arms simulated in one PyElastica simulator (one memory block).

    Gymnasium 1.x autoreset: ``NEXT_STEP`` (default; the step after an episode ends returns
    the reset observation, reward 0, and ignores that arm's action) or ``SAME_STEP`` (the
    reset observation comes at once; ``info["final_obs"]``/``info["final_info"]`` hold the end).
    """

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        n_sections: int = 8,
        scenario: str = "nominal",
        config: EnvConfig | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    ) -> None:
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if self.autoreset_mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode must be NextStep or SameStep")
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.batch = ArmBatch(n_sections, num_envs, scenario, config, autoreset=False)
        self.num_envs = self.batch.num_arms
        self.n_sections = self.batch.n
        self.single_observation_space, self.single_action_space = _spaces(self.batch)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._np_random, _ = gym.utils.seeding.np_random(seed if isinstance(seed, int) else seed[0])
            if self.batch.draws:
                self.batch.task_stream = TaskStream(seed if isinstance(seed, int) else seed[0])
        self._needs_reset[:] = False
        state = self.batch.reset()
        return state, _with_masks(_info(self.batch, None))

    def step(self, actions: np.ndarray):
        actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        pending = np.flatnonzero(self._needs_reset)
        if pending.size:
            actions = actions.copy()
            actions[pending] = 0.0
        result = self.batch.step(actions)
        info = _info(self.batch, result)
        state = result.state
        reward = result.reward.copy()
        terminated = result.terminated.copy()
        truncated = result.truncated.copy()
        done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            if pending.size:
                self.batch.reset_arms(pending)
                state = self.batch.state()
                reward[pending] = 0.0
                terminated[pending] = truncated[pending] = done[pending] = False
                for key, value in _info(self.batch, None).items():
                    info[key] = info[key].copy()
                    info[key][pending] = value[pending]
            self._needs_reset = done
        else:
            ended = np.flatnonzero(done)
            if ended.size:
                self.batch.reset_arms(ended)
                state = self.batch.state()
                info["final_obs"] = np.where(done[:, None], result.final_state, 0.0)
                info["final_info"] = _with_masks(dict(info))
                info["_final_obs"] = info["_final_info"] = done
        return state, reward, terminated, truncated, _with_masks(info)


def _with_masks(info: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Gymnasium's vector info convention: ``info["_key"]`` says which arms ``key`` is valid for."""
    every = next(iter(info.values()))
    valid = _all_valid(len(every))
    return {f"_{k}": valid for k in info if not k.startswith("_")} | info


@functools.lru_cache(maxsize=8)
def _all_valid(num_envs: int) -> np.ndarray:
    valid = np.ones(num_envs, dtype=bool)
    valid.flags.writeable = False
    return valid
