"""train.stagger_arms: the training arms' first episodes are cut at seeded random lengths."""

import numpy as np
import pytest

from softarm.envs.core import ArmBatch
from softarm.rl.train import Learner, resolve_spec
from tests.rl.rl_helpers import write_config

HORIZON = 40
BUDGET = {"updates": 2, "rollout_steps": 8 * HORIZON, "num_arms": 8, "checkpoint_every": 1}


def first_truncations(learner: Learner) -> np.ndarray:
    """The step at which each arm's first episode ends, under zero force (nothing succeeds)."""
    env, ended = learner.env, np.full(learner.env.num_arms, -1)
    for step in range(1, HORIZON + 1):
        result = env.step(np.zeros((env.num_arms, env.action_dim)))
        ended[(ended < 0) & (result.truncated | result.terminated)] = step
    return ended


@pytest.mark.parametrize("stagger", [False, True])
def test_first_episodes_end_in_lockstep_unless_staggered(tmp_path, stagger):
    config = write_config(
        tmp_path / "c.yaml", budget=BUDGET, train={"stagger_arms": stagger}, env={"task": {"horizon": HORIZON}}
    )
    ends = first_truncations(Learner(resolve_spec("ppo", 2, 3, "smoke", config)))
    assert (ends > 0).all()
    if stagger:
        assert len(set(ends)) > 4 and ends.min() >= 1 and ends.max() <= HORIZON
        again = first_truncations(Learner(resolve_spec("ppo", 2, 3, "smoke", config)))
        assert np.array_equal(ends, again)  # seeded
    else:
        assert set(ends) == {HORIZON}


def test_clock_values_are_checked():
    env = ArmBatch(2, 3)
    with pytest.raises(ValueError, match="steps must be"):
        env.start_clocks(np.array([0, 1, env.config.task.horizon]))
    env.start_clocks(np.array([0, 5, 9]))
    assert env.get_state()["t"].tolist() == [0, 5, 9]
