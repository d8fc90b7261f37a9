"""The reaching task's reward and termination rules (the paper's section II.D), on arrays of B arms.

:meth:`softarm.envs.core.ArmBatch.step` measures a step (distances, forces) and applies these.
"""

from __future__ import annotations

import numpy as np

from softarm.config import TaskParams


def rewards(task: TaskParams, delta: np.ndarray, cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The team reward r [B] and the per-agent rewards r_i [B, n] of one control step.

    ``delta`` [B, n] is how much closer each forcing point came to the target [m] (the last one
    is the tip), ``cost`` [B, n] each actuator's effort ||f_i|| / f_max:
    r = lambda_d * delta_tip - lambda_a * mean_i cost_i and
    r_i = 0.5 lambda_d delta_tip + 0.5 lambda_d delta_i - lambda_a cost_i.
    """
    reward = task.lambda_d * delta[:, -1] - task.lambda_a * cost.mean(axis=1)
    agent_rewards = 0.5 * task.lambda_d * (delta[:, -1:] + delta) - task.lambda_a * cost
    return reward, agent_rewards


def blown_up(positions: np.ndarray, task: TaskParams) -> np.ndarray:
    """[B] whether an arm's forcing points [B, n, 3] left the ``task.blowup_distance`` box or are
    not finite (NaN fails the comparison too, so this one test catches both)."""
    return ~(np.abs(positions) <= task.blowup_distance).all(axis=(1, 2))


def successes(task: TaskParams, within: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """[B] which episodes end as a success this step under ``task.success``: "reach", the tip
    ``within`` the radius now; "hold", ``inside`` it for ``task.hold_steps`` steps; "none", never."""
    if task.success == "reach":
        return within
    if task.success == "hold":
        return inside >= task.hold_steps
    return np.zeros(within.shape, dtype=bool)
