"""Gymnasium adapters: registration, API checks, vector env equal to single envs."""

import dataclasses
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import softarm  # noqa: F401  (registers SoftArm-v0)
from softarm.config import EnvConfig
from softarm.envs.gym_env import SoftArmEnv, SoftArmVectorEnv

SHORT = dataclasses.replace(
    EnvConfig(),
    task=dataclasses.replace(EnvConfig().task, horizon=7),
    disturbance=dataclasses.replace(EnvConfig().disturbance, step=3),  # within the horizon, so it acts
)


@pytest.mark.parametrize("scenario", ["nominal", "disturbance", "actuator_failure"])
def test_check_env_passes(scenario):
    env = gym.make("SoftArm-v0", n_sections=3, scenario=scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # advisory: unbounded Box and force units
        check_env(env.unwrapped)
    assert env.observation_space.shape == (21,)
    assert env.action_space.shape == (9,)


def test_make_vec_builds_one_block_for_all_arms():
    env = gym.make_vec("SoftArm-v0", num_envs=5, vectorization_mode="vector_entry_point", n_sections=4)
    assert isinstance(env, SoftArmVectorEnv)
    assert env.batch.sim.block.n_rods == 5
    obs, info = env.reset(seed=0)
    assert obs.shape == (5, 27)
    assert info["_tip_distance"].all()


def test_scenario_info_reports_onset_and_failure():
    env = SoftArmEnv(4, "disturbance")
    _, info = env.reset(seed=0)
    assert info["disturbance_step"] == env.batch.config.disturbance.step
    env = SoftArmEnv(4, "actuator_failure")
    _, info = env.reset(seed=0)
    assert info["failed_actuator"] == 1


@pytest.mark.parametrize("scenario", ["nominal", "disturbance"])
def test_vector_env_equals_single_envs_fed_the_same_seeds_and_actions(scenario):
    num = 4
    vec = SoftArmVectorEnv(num, 3, scenario, SHORT)
    singles = [SoftArmEnv(3, scenario, SHORT) for _ in range(num)]
    obs, _ = vec.reset(seed=[10 + i for i in range(num)])
    single_obs = np.stack([env.reset(seed=10 + i)[0] for i, env in enumerate(singles)])
    np.testing.assert_allclose(obs, single_obs, atol=1e-9, rtol=0)
    rng = np.random.default_rng(0)
    # Arm-dependent actions, and more steps than the horizon, so autoresets happen.
    scale = np.array([0.0, 5.0, 10.0, 15.0])[:, None]
    needs_reset = np.zeros(num, dtype=bool)
    resets = 0
    for _ in range(20):
        actions = scale * rng.uniform(-1, 1, size=(num, 9))
        obs, rew, term, trunc, _ = vec.step(actions)
        for i, env in enumerate(singles):
            if needs_reset[i]:  # NEXT_STEP: this step returns the reset observation
                single_obs[i], _ = env.reset()
                single_rew, single_term, single_trunc = 0.0, False, False
                resets += 1
            else:
                single_obs[i], single_rew, single_term, single_trunc, _ = env.step(actions[i])
            assert rew[i] == pytest.approx(single_rew, abs=1e-9)
            assert (term[i], trunc[i]) == (single_term, single_trunc)
            needs_reset[i] = single_term or single_trunc
        np.testing.assert_allclose(obs, single_obs, atol=1e-9, rtol=0)
    assert resets >= num


def test_same_step_autoreset_returns_final_obs():
    vec = SoftArmVectorEnv(2, 2, "nominal", SHORT, autoreset_mode=AutoresetMode.SAME_STEP)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    start, _ = vec.reset(seed=0)
    actions = np.full((2, 6), 4.0)
    for _ in range(SHORT.task.horizon):
        obs, _, term, trunc, info = vec.step(actions)
    assert trunc.all() and not term.any()
    np.testing.assert_array_equal(obs, start)
    assert info["_final_obs"].all()
    assert not np.allclose(info["final_obs"], start)
    obs, rew, _, _, _ = vec.step(actions)
    assert not np.allclose(obs, start) and np.all(rew != 0.0), "the next step already acts"
