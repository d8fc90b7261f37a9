"""The reward and termination rules, on hand-made arrays."""

import numpy as np
import pytest

from softarm.config import TaskParams
from softarm.envs.reward import blown_up, rewards, successes


def test_rewards_are_the_papers_team_and_per_agent_equations():
    task = TaskParams(lambda_d=10.0, lambda_a=1e-3)
    delta = np.array([[0.01, 0.02, 0.04]])
    cost = np.array([[0.5, 1.0, 0.0]])
    reward, agent_rewards = rewards(task, delta, cost)
    np.testing.assert_allclose(reward, [10.0 * 0.04 - 1e-3 * 0.5])
    np.testing.assert_allclose(agent_rewards, [[0.25 - 5e-4, 0.3 - 1e-3, 0.4]])


def test_blown_up_catches_an_arm_out_of_the_box_or_not_finite():
    task = TaskParams(blowup_distance=10.0)
    positions = np.zeros((4, 2, 3))
    positions[1, 0, 2] = 10.5
    positions[2, 1, 0] = np.nan
    positions[3, 1, 1] = -10.0  # on the box's face: still inside
    assert blown_up(positions, task).tolist() == [False, True, True, False]


@pytest.mark.parametrize(
    "rule, expected", [("reach", [True, True, False]), ("hold", [False, True, False]), ("none", [False] * 3)]
)
def test_success_rules(rule, expected):
    within = np.array([True, True, False])
    inside = np.array([1, 3, 0])
    assert successes(TaskParams(success=rule, hold_steps=3), within, inside).tolist() == expected
