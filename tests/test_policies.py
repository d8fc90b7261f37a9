"""Baseline policies: shapes, bounds, determinism."""

import numpy as np

from softarm.envs.core import ArmBatch
from softarm.policies import RandomPolicy, ScriptedPolicy


def test_random_policy_is_bounded_and_seeded():
    state = ArmBatch(3, 4).reset()
    a = RandomPolicy(3, seed=1).act(state)
    b = RandomPolicy(3, seed=1).act(state)
    assert a.shape == (4, 9)
    assert np.abs(a).max() <= 15.0
    np.testing.assert_array_equal(a, b)
    assert np.abs(a).std() > 1.0


def test_scripted_policy_pushes_the_tip_toward_the_target():
    batch = ArmBatch(2, 1)
    state = batch.reset()
    policy = ScriptedPolicy(2)
    np.testing.assert_allclose(policy.reference[-1], batch.target)
    forces = policy.act(state).reshape(2, 3)
    direction = batch.target - batch.rest_positions[-1]
    assert forces[1] @ direction > 0
    assert np.abs(forces).max() <= 15.0
