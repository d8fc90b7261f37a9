"""Soft-arm environments: the batched task core, Gymnasium and PettingZoo adapters."""

from softarm.envs.core import ArmBatch, StepResult, forcing_nodes
from softarm.envs.gym_env import SoftArmEnv, SoftArmVectorEnv
from softarm.envs.multiagent import SoftArmParallelEnv, parallel_env
from softarm.envs.observations import agent_observations

__all__ = [
    "ArmBatch",
    "SoftArmEnv",
    "SoftArmParallelEnv",
    "SoftArmVectorEnv",
    "StepResult",
    "agent_observations",
    "forcing_nodes",
    "parallel_env",
]
