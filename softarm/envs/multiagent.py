"""PettingZoo view of one arm: one agent per section (the paper's distributed setting).

Agents ``section_0 .. section_{n-1}``; agent i observes o_i = [id_i, p_i, f_i, g, p_-i, f_-i]
(6n+4; with ``env.observation.kind: local`` its k-neighbourhood, 10+14k), acts with its own 3-D
force (N) and receives r_i. ``state()`` is the global state s for a centralised critic. The
batched form for learners is :meth:`ArmBatch.agent_observations` ([B, n, agent_obs_dim]) with
:attr:`StepResult.agent_rewards` ([B, n]).
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from pettingzoo import ParallelEnv

from softarm.config import EnvConfig
from softarm.envs.core import ArmBatch


class SoftArmParallelEnv(ParallelEnv):
    metadata: ClassVar[dict] = {"name": "softarm_v0", "render_modes": []}

    def __init__(self, n_sections: int = 8, scenario: str = "nominal", config: EnvConfig | None = None) -> None:
        self.batch = ArmBatch(n_sections, 1, scenario, config, autoreset=False)
        self.n_sections = self.batch.n
        self.possible_agents = [f"section_{i}" for i in range(self.n_sections)]
        self.agents: list[str] = []
        f_max = self.batch.task.f_max
        self._observation_space = gym.spaces.Box(-np.inf, np.inf, (self.batch.agent_obs_dim,), np.float64)
        self._action_space = gym.spaces.Box(-f_max, f_max, (3,), np.float64)
        self.state_space = gym.spaces.Box(-np.inf, np.inf, (self.batch.state_dim,), np.float64)

    def observation_space(self, agent: str) -> gym.spaces.Box:
        return self._observation_space

    def action_space(self, agent: str) -> gym.spaces.Box:
        return self._action_space

    def state(self) -> np.ndarray:
        return self.batch.state()[0]

    def _observations(self, state: np.ndarray) -> dict[str, np.ndarray]:
        obs = self.batch.agent_observations(state[None])[0]
        return {agent: obs[i] for i, agent in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        self.agents = list(self.possible_agents)
        state = self.batch.reset()[0]
        return self._observations(state), {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        joint = np.zeros((1, 3 * self.n_sections))
        for i, agent in enumerate(self.possible_agents):
            if agent in actions:
                joint[0, 3 * i : 3 * i + 3] = actions[agent]
        result = self.batch.step(joint)
        obs = self._observations(result.state[0])
        rewards = {agent: float(result.agent_rewards[0, i]) for i, agent in enumerate(self.agents)}
        terminated = {agent: bool(result.terminated[0]) for agent in self.agents}
        truncated = {agent: bool(result.truncated[0]) for agent in self.agents}
        info = {
            "tip_distance": float(result.tip_distance[0]),
            "is_success": bool(result.success[0]),
            "unstable": bool(result.unstable[0]),
            "episode_step": int(result.episode_step[0]),
        }
        infos = {agent: dict(info) for agent in self.agents}
        obs = {agent: obs[agent] for agent in self.agents}
        if result.terminated[0] or result.truncated[0]:
            self.agents = []
        return obs, rewards, terminated, truncated, infos


def parallel_env(n_sections: int = 8, scenario: str = "nominal", config: EnvConfig | None = None) -> SoftArmParallelEnv:
    """The PettingZoo ``ParallelEnv`` of one arm with ``n_sections`` agents."""
    return SoftArmParallelEnv(n_sections=n_sections, scenario=scenario, config=config)
