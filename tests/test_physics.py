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


def test_the_discrete_arms_own_figures():
    """The clamp holds node 0 and element 0's directors: the first half element is rigid, so the
    12-element arm is stiffer than the continuum beam (docs/physics.md)."""
    from softarm.physics_study import beam_figures, first_bending_mode, static_tip_deflection

    beam = beam_figures(CONFIG)
    assert beam["EI_Nm2"] == pytest.approx(4.909, abs=1e-3)
    assert beam["first_mode_rad_s"] == pytest.approx(2.78, abs=0.005)
    deflection, _ = static_tip_deflection(CONFIG, force=0.01)
    assert deflection / 0.01 / beam["compliance_m_per_N"] == pytest.approx(0.884, abs=0.002)
    assert first_bending_mode(CONFIG) == pytest.approx(3.005, abs=0.01)


def test_a_finer_rod_converges_toward_the_beam():
    from softarm.physics_study import beam_figures, static_tip_deflection, with_elements

    fine = with_elements(CONFIG, 24)
    assert (fine.physics.n_elements, fine.physics.dt, fine.substeps) == (24, 2.5e-4, 8)
    deflection, _ = static_tip_deflection(fine, force=0.01)
    assert deflection / 0.01 / beam_figures(CONFIG)["compliance_m_per_N"] == pytest.approx(0.944, abs=0.002)
    batch = ArmBatch(4, 1, config=fine)
    np.testing.assert_array_equal(batch.nodes, [6, 12, 18, 24])
    assert batch.rest_positions.shape == (25, 3)
