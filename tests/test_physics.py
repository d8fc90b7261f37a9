"""The physics study of docs/physics.md as tests: convergence in dt, stability, a real task."""

import numpy as np
import pytest

from softarm.config import EnvConfig
from softarm.envs.core import ArmBatch
from softarm.evaluation.policies import RandomPolicy, ScriptedPolicy
from softarm.physics_study import convergence, full_force_stability

CONFIG = EnvConfig()
GRID = (2, 3, 4, 6, 8, 12)


@pytest.mark.parametrize("n", [2, 12])
def test_chosen_dt_is_within_1mm_of_a_quarter_of_it(n):
    result = convergence(CONFIG, n, steps=1000, seed=0)
    assert result["max_dev_dt_vs_dt4_m"] < 1e-3
    # Halving dt brings the trajectory closer to dt/4: a convergent scheme, not noise.
    assert result["max_dev_dt2_vs_dt4_m"] < result["max_dev_dt_vs_dt4_m"]


def test_full_force_for_a_whole_episode_stays_stable():
    for n in (2, 12):
        result = full_force_stability(CONFIG, n)
        assert result["finite"]
        assert result["max_node_distance_m"] < CONFIG.physics.length * 1.05


def test_target_is_far_from_the_rest_tip():
    batch = ArmBatch(2, 1)
    assert batch.rest_tip_distance >= 0.3


def run_episodes(n, policy, num_arms, seed=0):
    rng = np.random.default_rng(seed)
    batch = ArmBatch(n, num_arms, autoreset=False)
    state = batch.reset()
    success = np.zeros(num_arms, dtype=bool)
    done = np.zeros(num_arms, dtype=bool)
    while not done.all():
        result = batch.step(policy.act(state, rng.uniform(size=(num_arms, 3 * n))))
        ended = (result.terminated | result.truncated) & ~done
        success |= ended & result.success
        done |= ended
        state = result.state
    return success


@pytest.mark.parametrize("n", GRID)
def test_scripted_controller_reaches_the_target_for_every_n(n):
    assert run_episodes(n, ScriptedPolicy(n, CONFIG), 1).all()


def test_random_policy_almost_never_succeeds():
    rates = [run_episodes(n, RandomPolicy(n, CONFIG), 16, seed=n).mean() for n in (2, 8, 12)]
    assert max(rates) < 0.05
