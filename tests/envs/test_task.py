"""The task family (softarm.envs.task) in the batch: targets, starts, pushes, failures, hold, tracking."""

import dataclasses
import hashlib

import numpy as np
import pytest

from softarm.config import DisturbanceParams, EnvConfig, FailureParams, TaskParams
from softarm.envs import SoftArmEnv
from softarm.envs.core import ArmBatch
from softarm.envs.task import (
    EVALUATION,
    N_DRAWS,
    TRAINING,
    TaskStream,
    arc_angles,
    arc_points,
    arc_tip,
    bent_shape,
    episode_draws,
    needs_draws,
    sample_tasks,
)

PAPER_BATCH_DIGESTS = {
    "nominal": "6e3b4bbf4d8ba878",
    "disturbance": "0dbf2d8c7cc87acd",
    "actuator_failure": "72fecfb9b688540e",
}
"""What :func:`batch_digest` gave with the code before the task family (the default config): the
paper's task is bit for bit what it was."""


def digest(arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()[:16]


def batch_digest(scenario: str, config: EnvConfig | None = None) -> str:
    batch = ArmBatch(4, 3, scenario, config, autoreset=True)
    rng = np.random.default_rng(7)
    out = [batch.reset()]
    for _ in range(60):  # past the push at step 30
        r = batch.step(rng.uniform(-15, 15, (3, 12)))
        out += [r.state, r.final_state, r.reward, r.agent_rewards, r.terminated, r.tip_distance, r.positions]
    return digest(out)


@pytest.mark.parametrize("scenario", sorted(PAPER_BATCH_DIGESTS))
def test_the_paper_task_is_bit_identical_to_before_the_family(scenario):
    assert batch_digest(scenario) == PAPER_BATCH_DIGESTS[scenario]
    spelled = EnvConfig(task=TaskParams(target_mode="fixed", start="rest", success="reach"))
    assert batch_digest(scenario, spelled) == PAPER_BATCH_DIGESTS[scenario]
    assert not needs_draws(EnvConfig(), scenario) and "task.count" not in ArmBatch(2, 1, scenario).get_state()


def test_the_paper_target_is_a_member_of_the_family():
    np.testing.assert_allclose(arc_tip(1.0, np.pi / 4, 1.0), TaskParams().target, atol=1e-4)
    np.testing.assert_allclose(arc_tip(0.0, 1.0, 2.0), [2.0, 0.0, 0.0])
    theta, phi = np.array([0.3, 1.0, 1.5, 2.5]), np.array([0.0, 2.0, -1.0, 3.0])
    back = arc_angles(arc_tip(theta, phi, 1.0))
    np.testing.assert_allclose(back[0], theta, atol=1e-12)
    np.testing.assert_allclose(back[1], phi, atol=1e-12)
    # Points along the arc: equal arc steps have equal chords, the last one is the tip.
    g = arc_tip(theta, phi, 1.0)
    points = arc_points(g, np.linspace(0, 1, 5))
    np.testing.assert_allclose(points[:, -1], g, atol=1e-12)
    chords = np.linalg.norm(np.diff(points, axis=1), axis=-1)
    np.testing.assert_allclose(chords, chords[:, :1].repeat(4, axis=1), atol=1e-12)


def test_a_bent_start_is_an_unstretched_unsheared_arc_with_element_0_clamped():
    rest = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    positions, directors = bent_shape(np.array([0.0, 0.8]), np.array([0.0, 2.0]), rest, 1.0, 12)
    assert positions.shape == (2, 13, 3) and directors.shape == (2, 3, 3, 12)
    np.testing.assert_allclose(positions[0, :, 0], np.linspace(0, 1, 13), atol=1e-15)
    tangents = np.diff(positions, axis=1) * 12
    np.testing.assert_allclose(np.linalg.norm(tangents, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(directors[:, 2].transpose(0, 2, 1), tangents, atol=1e-12)  # d3 along the element
    frames = np.einsum("kijn,kljn->kiln", directors, directors)
    np.testing.assert_allclose(frames, np.broadcast_to(np.eye(3)[None, :, :, None], frames.shape), atol=1e-12)
    np.testing.assert_allclose(directors[:, :, :, 0], np.broadcast_to(rest, (2, 3, 3)), atol=1e-15)
    # The tip's tangent is turned by theta in the plane phi.
    np.testing.assert_allclose(tangents[1, -1], [np.cos(0.8), np.sin(0.8) * np.cos(2.0), np.sin(0.8) * np.sin(2.0)])


def test_draws_depend_on_seed_episode_and_stream_only():
    a = episode_draws(3, np.array([0, 1, 2, 7]), EVALUATION)
    assert a.shape == (4, N_DRAWS) and ((a > 0) & (a < 1)).all()
    np.testing.assert_array_equal(episode_draws(3, np.array([7, 1]), EVALUATION), a[[3, 1]])
    assert not np.isin(episode_draws(3, np.array([0, 1, 2, 7]), TRAINING), a).any()  # held out
    assert not np.isin(episode_draws(4, np.array([0, 1, 2, 7]), EVALUATION), a).any()
    stream = TaskStream(3)
    np.testing.assert_array_equal(np.concatenate([stream.draw(2), stream.draw(3)]), TaskStream(3).draw(5))
    assert stream.count == 5


FAMILY = EnvConfig(
    task=TaskParams(target_mode="sampled", start="perturbed", success="hold", hold_steps=5, horizon=60),
    disturbance=DisturbanceParams(step_range=(3, 9), impulse_range=(0.5, 1.5), random_direction=True),
    failure=FailureParams(random_actuator=True, step_range=(2, 6)),
)


@pytest.mark.parametrize("scenario", ["nominal", "disturbance", "actuator_failure"])
def test_sampled_parameters_stay_in_their_ranges(scenario):
    tasks = sample_tasks(FAMILY, 4, scenario, episode_draws(0, np.arange(400), EVALUATION))
    assert (tasks.theta >= 0.3).all() and (tasks.theta <= 1.5).all() and np.ptp(tasks.theta) > 1.1
    assert (tasks.phi >= 0).all() and (tasks.phi <= 2 * np.pi).all() and np.ptp(tasks.phi) > 6.0
    np.testing.assert_allclose(tasks.target, arc_tip(tasks.theta, tasks.phi, 1.0))
    assert (tasks.start_theta <= 0.5).all()
    if scenario == "disturbance":
        assert set(tasks.push_step) == set(range(3, 10))
        impulse = np.linalg.norm(tasks.push_force, axis=1) * FAMILY.task.control_dt
        np.testing.assert_allclose(impulse, tasks.push_impulse)
        assert (impulse >= 0.5).all() and (impulse <= 1.5).all()
        assert (tasks.push_force[:, 0] == 0).all() and np.ptp(tasks.push_angle) > 6.0  # perpendicular to the rod
    else:
        assert (tasks.push_step == -1).all() and np.isnan(tasks.push_impulse).all()
    if scenario == "actuator_failure":
        assert set(tasks.failed_actuator) == {0, 1, 2, 3} and set(tasks.failure_step) == set(range(2, 7))
    else:
        assert (tasks.failed_actuator == -1).all()


def test_episodes_start_bent_toward_their_own_target():
    batch = ArmBatch(4, 3, "nominal", FAMILY, autoreset=False)
    draws = episode_draws(0, np.arange(3), EVALUATION)
    batch.reset_arms(np.arange(3), draws)
    expected = sample_tasks(FAMILY, 4, "nominal", draws)
    state = batch.state()
    np.testing.assert_array_equal(state[:, -3:], expected.target)
    np.testing.assert_array_equal(batch.targets, expected.target)
    positions = batch.sim.positions
    assert (np.abs(positions[:, 1:, 1:]).max(axis=(1, 2)) > 1e-3).all()  # bent ...
    rest = batch.rest_positions[None, :2].repeat(3, axis=0)
    np.testing.assert_array_equal(positions[:, :2], rest)  # ... past element 0
    np.testing.assert_allclose(batch.tip_distance, np.linalg.norm(positions[:, -1] - expected.target, axis=1))
    r = batch.step(np.zeros((3, 12)))  # released: it moves, the clamp holds
    assert np.isfinite(r.state).all()
    np.testing.assert_allclose(r.positions[:, 0], 0.0, atol=1e-12)


def test_pushes_and_failures_follow_each_arms_draws():
    config = dataclasses.replace(FAMILY, task=dataclasses.replace(FAMILY.task, start="rest"))
    pushed = ArmBatch(2, 4, "disturbance", config, autoreset=False)
    quiet = ArmBatch(2, 4, "nominal", config, autoreset=False)
    draws = episode_draws(5, np.arange(4), EVALUATION)
    pushed.reset_arms(np.arange(4), draws)
    quiet.reset_arms(np.arange(4), draws)
    np.testing.assert_array_equal(pushed.targets, quiet.targets)  # the same episodes but for the push
    for t in range(10):
        a, b = pushed.step(np.zeros((4, 6))), quiet.step(np.zeros((4, 6)))
        apart = np.abs(a.positions - b.positions).max(axis=(1, 2)) > 0
        np.testing.assert_array_equal(apart, t >= pushed.tasks.push_step)

    failing = ArmBatch(4, 4, "actuator_failure", config, autoreset=False)
    failing.reset_arms(np.arange(4), draws)
    for t in range(8):
        forces = failing.applied_forces(np.ones((4, 12))).reshape(4, 4, 3)
        dead = np.zeros((4, 4), dtype=bool)
        dead[np.arange(4), failing.tasks.failed_actuator] = t >= failing.tasks.failure_step
        np.testing.assert_array_equal(forces == 0, np.repeat(dead[:, :, None], 3, axis=2))
        failing.step(np.zeros((4, 12)))


def _hold_at_target(success: str, hold_steps: int = 4):
    """One arm whose target is its rest tip, so it is within the radius from the first step."""
    config = EnvConfig(task=TaskParams(target=(1.0, 0.0, 0.0), success=success, hold_steps=hold_steps, horizon=30))
    batch = ArmBatch(2, 1, config=config, autoreset=False)
    batch.reset()
    return batch, [batch.step(np.zeros((1, 6))) for _ in range(hold_steps)]


def test_hold_succeeds_after_hold_steps_consecutive_steps_within_the_radius():
    _, steps = _hold_at_target("reach")
    assert steps[0].success[0] and steps[0].terminated[0]
    batch, steps = _hold_at_target("hold")
    assert [bool(s.success[0]) for s in steps] == [False, False, False, True]
    assert steps[-1].terminated[0] and batch.inside[0] == 4
    _, steps = _hold_at_target("none")
    assert not any(s.success[0] or s.terminated[0] for s in steps)
    # Leaving the ball starts the count again.
    batch, _ = _hold_at_target("hold", hold_steps=20)
    batch.targets[:] = [2.0, 0.0, 0.0]
    assert not batch.step(np.zeros((1, 6))).success[0] and batch.inside[0] == 0


def test_a_moving_target_is_in_the_state_and_moves_smoothly_in_the_family():
    config = EnvConfig(task=TaskParams(target_mode="moving", success="none", horizon=400, target_frequency=1.0))
    batch = ArmBatch(2, 2, config=config, autoreset=False)
    batch.reset_arms(np.arange(2), episode_draws(1, np.arange(2), EVALUATION))
    targets = [batch.state()[:, -3:]]
    for _ in range(400):
        targets.append(batch.step(np.zeros((2, 6))).state[:, -3:])
    targets = np.array(targets)
    theta, _ = arc_angles(targets)
    assert (theta >= 0.3 - 1e-9).all() and (theta <= 1.5 + 1e-9).all()
    speed = np.linalg.norm(np.diff(targets, axis=0), axis=-1) / config.task.control_dt
    assert speed.max() < 10.0 and np.linalg.norm(targets[-1] - targets[0], axis=-1).min() > 0.05
    step = np.linalg.norm(np.diff(targets, axis=0), axis=-1).max()
    assert np.linalg.norm(np.diff(targets, 2, axis=0), axis=-1).max() < 0.05 * step  # smooth: no jumps


def test_a_state_with_tasks_resumes_every_arm_bit_identically():
    a = ArmBatch(3, 4, "disturbance", FAMILY, task_stream=TaskStream(9))
    a.reset()
    rng = np.random.default_rng(0)
    for _ in range(75):  # past the horizon: every arm has started a second episode
        a.step(rng.uniform(-15, 15, (4, 9)))
    b = ArmBatch(3, 4, "disturbance", FAMILY, task_stream=TaskStream(9))
    b.set_state(a.get_state())
    assert b.task_stream.count == a.task_stream.count > 4  # some episodes ended and drew
    for _ in range(40):
        actions = rng.uniform(-15, 15, (4, 9))
        ra, rb = a.step(actions), b.step(actions)
        np.testing.assert_array_equal(ra.state, rb.state)
        np.testing.assert_array_equal(ra.success, rb.success)


def test_the_gym_env_seeds_its_task_stream():
    config = EnvConfig(task=TaskParams(target_mode="sampled"))
    one, two = SoftArmEnv(2, config=config), SoftArmEnv(2, config=config)
    first = one.reset(seed=4)[1]["target"]
    np.testing.assert_array_equal(two.reset(seed=4)[1]["target"], first)
    assert not np.array_equal(one.reset()[1]["target"], first)


def test_the_batch_refuses_more_sections_than_elements():
    config = EnvConfig(physics=dataclasses.replace(EnvConfig().physics, n_elements=6))
    with pytest.raises(ValueError, match="physics.n_elements=6 must be at least n_sections=8"):
        ArmBatch(8, 1, config=config)
    assert ArmBatch(6, 1, config=config).sim.n_nodes == 7
