"""The task core: rewards, termination, scenarios, resets, bad input."""

import dataclasses
import re

import numpy as np
import pytest

from softarm.config import DisturbanceParams, EnvConfig, FailureParams, PhysicsParams, TaskParams
from softarm.envs.core import ArmBatch, forcing_nodes
from softarm.envs.observations import split_state

CONFIG = EnvConfig()


@pytest.mark.parametrize(
    "n, nodes",
    [
        (1, [12]),
        (2, [6, 12]),
        (3, [4, 8, 12]),
        (4, [3, 6, 9, 12]),
        (8, [2, 3, 5, 6, 8, 9, 11, 12]),
        (12, list(range(1, 13))),
    ],
)
def test_forcing_nodes_are_spread_evenly_and_end_at_the_tip(n, nodes):
    assert forcing_nodes(n).tolist() == nodes


def test_reward_matches_the_equations_on_a_hand_computed_step():
    n = 2
    batch = ArmBatch(n, 1, autoreset=False)
    state0 = batch.reset()
    g = np.asarray(CONFIG.task.target)
    p0, _, _ = split_state(state0, n)
    action = np.array([[3.0, -4.0, 0.0, 20.0, 0.0, -20.0]])  # the second actuator is clipped to 15 N
    result = batch.step(action)
    p1, f1, _ = split_state(result.state, n)
    np.testing.assert_array_equal(f1[0], [[3.0, -4.0, 0.0], [15.0, 0.0, -15.0]])
    d0 = np.linalg.norm(p0[0] - g, axis=1)
    d1 = np.linalg.norm(p1[0] - g, axis=1)
    delta_tip, delta = d0[-1] - d1[-1], d0 - d1
    cost = np.array([5.0, np.sqrt(450.0)]) / 15.0
    lam_d, lam_a = 10.0, 1e-3
    assert result.reward[0] == pytest.approx(lam_d * delta_tip - lam_a * cost.mean(), abs=1e-12)
    np.testing.assert_allclose(
        result.agent_rewards[0], 0.5 * lam_d * delta_tip + 0.5 * lam_d * delta - lam_a * cost, atol=1e-12
    )
    assert result.action_norm[0] == pytest.approx(np.sqrt(25.0 + 450.0))
    assert result.tip_distance[0] == pytest.approx(d1[-1])
    assert abs(delta_tip) > 1e-6, "the step moved the tip"


def test_termination_on_success_and_truncation_at_horizon_are_kept_apart():
    config = dataclasses.replace(CONFIG, task=dataclasses.replace(CONFIG.task, horizon=5))
    far = ArmBatch(2, 1, config=config, autoreset=False)
    far.reset()
    for _ in range(5):
        result = far.step(np.zeros((1, 6)))
    assert result.truncated[0] and not result.terminated[0] and result.episode_step[0] == 5
    near = dataclasses.replace(config, task=dataclasses.replace(config.task, target=(1.0, 0.0, 0.0)))
    batch = ArmBatch(2, 1, config=near, autoreset=False)
    batch.reset()
    result = batch.step(np.zeros((1, 6)))
    assert result.terminated[0] and result.success[0] and not result.truncated[0]


def test_autoreset_keeps_final_state_and_starts_a_new_episode():
    config = dataclasses.replace(CONFIG, task=dataclasses.replace(CONFIG.task, horizon=3))
    batch = ArmBatch(2, 2, config=config, autoreset=True)
    start = batch.reset()
    actions = np.full((2, 6), 5.0)
    for _ in range(3):
        result = batch.step(actions)
    assert result.truncated.all()
    np.testing.assert_array_equal(result.state, start)
    assert not np.allclose(result.final_state, start)
    assert (batch.t == 0).all()
    # The step's distances are the final state's, not the rest distances autoreset wrote back.
    tip = split_state(result.final_state, 2)[0][:, -1]
    np.testing.assert_allclose(result.tip_distance, np.linalg.norm(tip - np.asarray(config.task.target), axis=1))
    assert (np.abs(result.tip_distance - batch.rest_tip_distance) > 1e-6).all()


def test_step_result_positions_are_the_rods_after_the_step():
    batch = ArmBatch(2, 3, autoreset=False)
    batch.reset()
    result = batch.step(np.full((3, 6), 5.0))
    assert result.positions.shape == (3, 13, 3)
    np.testing.assert_array_equal(result.positions, batch.sim.positions)
    # The forcing nodes are the state's positions; the tip is the last node.
    np.testing.assert_array_equal(result.positions[:, batch.nodes], split_state(result.state, 2)[0])
    assert not np.allclose(result.positions, batch.rest_positions)
    result.positions[...] = 0.0  # a copy: writing it changes no rod
    assert np.abs(batch.sim.positions).max() > 0


def test_non_finite_state_ends_the_episode_as_unstable_without_nan():
    batch = ArmBatch(2, 3, autoreset=False)
    batch.reset()
    batch.sim.block.position_collection[:, batch.sim.collection.rod_stride + 5] = np.nan  # arm 1, node 5
    result = batch.step(np.zeros((3, 6)))
    assert result.unstable.tolist() == [False, True, False]
    assert result.terminated[1] and not result.success[1]
    assert np.isfinite(result.state).all() and np.isfinite(result.reward).all()
    assert np.isfinite(result.agent_rewards).all()
    # The blown-up arm was put back at rest, and its neighbours never saw the NaN.
    assert np.isfinite(batch.sim.positions).all()
    np.testing.assert_array_equal(result.positions[1], batch.rest_positions)
    result = batch.step(np.ones((3, 6)))
    assert not result.unstable.any()


def test_disturbance_moves_the_mid_span_node_at_its_step():
    onset = 3
    config = dataclasses.replace(CONFIG, disturbance=DisturbanceParams(step=onset))
    nominal = ArmBatch(4, 1, "nominal", config, autoreset=False)
    disturbed = ArmBatch(4, 1, "disturbance", config, autoreset=False)
    assert disturbed.disturbance_step == onset
    nominal.reset()
    disturbed.reset()
    actions = np.full((1, 12), 2.0)
    for step in range(onset + 3):
        nominal.step(actions)
        disturbed.step(actions)
        gap = np.linalg.norm(disturbed.sim.positions[0, 6] - nominal.sim.positions[0, 6])
        if step < onset:
            assert gap == 0.0
    assert gap > 1e-3
    direction = np.asarray(config.disturbance.force) / np.linalg.norm(config.disturbance.force)
    push = disturbed.sim.positions[0, 6] - nominal.sim.positions[0, 6]
    assert push @ direction > 0.9 * np.linalg.norm(push)


def test_failed_actuator_node_receives_no_force():
    config = dataclasses.replace(CONFIG, failure=FailureParams(actuator=2, step=2))
    batch = ArmBatch(4, 1, "actuator_failure", config, autoreset=False)
    assert batch.failed_actuator == 2
    batch.reset()
    actions = np.full((1, 12), 7.0)
    node = batch.nodes[2]
    for step in range(4):
        result = batch.step(actions)
        held = batch.sim.collection.hold_forces[:, 0, node]
        _, forces, _ = split_state(result.state, 4)
        if step < 2:
            np.testing.assert_array_equal(held, 7.0)
        else:
            np.testing.assert_array_equal(held, 0.0)
            np.testing.assert_array_equal(forces[0, 2], 0.0)
            np.testing.assert_array_equal(forces[0, [0, 1, 3]], 7.0)


def test_default_failed_actuator_is_the_middle_one():
    assert ArmBatch(8, 1, "actuator_failure").failed_actuator == 3
    assert ArmBatch(2, 1, "actuator_failure").failed_actuator == 0


def test_get_set_state_resumes_every_arm_mid_episode():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-15, 15, size=(30, 2, 6))
    a = ArmBatch(2, 2)
    a.reset()
    for act in actions[:10]:
        a.step(act)
    b = ArmBatch(2, 2)
    b.set_state(a.get_state())
    for act in actions[10:]:
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra.state, rb.state)
        np.testing.assert_array_equal(ra.reward, rb.reward)


@pytest.mark.parametrize("n", [0, 13, -1, 2.5, True])
def test_bad_n_sections_is_rejected_by_name(n):
    with pytest.raises(ValueError, match=r"n_sections must be an integer in 1\.\.12"):
        ArmBatch(n, 1)


def test_unknown_scenario_is_rejected_by_name():
    with pytest.raises(ValueError, match="scenario must be one of nominal, disturbance, actuator_failure"):
        ArmBatch(2, 1, "earthquake")


def test_failed_actuator_outside_the_arm_is_rejected():
    config = dataclasses.replace(CONFIG, failure=FailureParams(actuator=4))
    with pytest.raises(ValueError, match=r"failure.actuator must be in 0\.\.3"):
        ArmBatch(4, 1, "actuator_failure", config)


@pytest.mark.parametrize("dt", [0.0, -1e-4])
def test_non_positive_dt_is_rejected(dt):
    with pytest.raises(ValueError, match="physics.dt"):
        EnvConfig(physics=PhysicsParams(dt=dt))


def test_dt_that_does_not_divide_control_dt_is_rejected():
    with pytest.raises(ValueError, match="physics.dt"):
        ArmBatch(2, 1, config=EnvConfig(physics=PhysicsParams(dt=3e-4)))


def test_bad_actions_are_rejected():
    batch = ArmBatch(2, 2)
    batch.reset()
    with pytest.raises(ValueError, match="shape"):
        batch.step(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="finite"):
        batch.step(np.full((2, 6), np.nan))


def test_bad_task_parameters_are_rejected_by_name():
    with pytest.raises(ValueError, match="task.horizon"):
        TaskParams(horizon=0)
    with pytest.raises(ValueError, match="task.f_max"):
        TaskParams(f_max=-1.0)


@pytest.mark.parametrize(
    ("scenario", "config", "error"),
    [
        ("disturbance", EnvConfig(disturbance=DisturbanceParams(step=5000)), "disturbance.step=5000"),
        ("actuator_failure", EnvConfig(failure=FailureParams(step=1000)), "failure.step=1000"),
        (
            "disturbance",
            EnvConfig(disturbance=DisturbanceParams(step_range=(10, 1000))),
            "disturbance.step_range[1]=1000",
        ),
    ],
)
def test_an_onset_past_the_horizon_is_refused_where_the_scenario_runs(scenario, config, error):
    """Accepted, the scenario ran as nominal (100 % success) with the onset recorded as if it happened."""
    with pytest.raises(
        ValueError, match=rf"^{re.escape(error)} is beyond the episode: task.horizon=1000 control steps"
    ):
        ArmBatch(2, 1, scenario, config)
    ArmBatch(2, 1, "nominal", config)  # the event is not run there
    short = dataclasses.replace(config, task=TaskParams(horizon=5))
    ArmBatch(2, 1, "nominal", short)
    ArmBatch(
        2,
        1,
        scenario,
        dataclasses.replace(config, disturbance=DisturbanceParams(step=999), failure=FailureParams(step=999)),
    )
