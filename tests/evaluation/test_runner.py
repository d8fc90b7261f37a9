"""The episode runner: metrics, shard and batch-size independence, scenario columns, the steps sample."""

import itertools

import numpy as np
import polars as pl
import pyarrow as pa
import pytest

from softarm.config import DisturbanceParams, EnvConfig, TaskParams
from softarm.envs.core import StepResult
from softarm.evaluation.policies import RandomPolicy, ScriptedPolicy
from softarm.evaluation.runner import EpisodeAccumulator, run_episodes
from softarm.evaluation.trained import load_policy

SHORT = EnvConfig(task=TaskParams(horizon=40), disturbance=DisturbanceParams(step=5))


def _step(reward, distance, norm, step, success=False, truncated=False):
    one = lambda v, dtype=float: np.array([v], dtype=dtype)  # noqa: E731
    return StepResult(
        state=np.zeros((1, 9)),
        final_state=np.zeros((1, 9)),
        reward=one(reward),
        agent_rewards=np.zeros((1, 1)),
        terminated=one(success, bool),
        truncated=one(truncated, bool),
        success=one(success, bool),
        unstable=one(False, bool),
        tip_distance=one(distance),
        episode_step=one(step, np.int64),
        action_norm=one(norm),
        positions=np.zeros((1, 13, 3)),
    )


def test_metrics_of_a_hand_made_episode():
    acc = EpisodeAccumulator(1, onset_step=1)
    acc.start(np.array([0]))
    steps = [_step(1.0, 0.5, 2.0, 1), _step(2.0, 0.2, 4.0, 2), _step(3.0, 0.025, 6.0, 3, success=True)]
    for s, saturated in zip(steps, (0.0, 0.5, 1.0)):
        acc.observe(s, np.array([True]), np.array([saturated]))
    m = acc.finish(steps[-1], np.array([0]), np.array([4]))
    assert m.episode.tolist() == [4]
    assert m.success.tolist() == [True] and m.truncated.tolist() == [False]
    assert m.episode_length.tolist() == [3]
    assert m.final_distance.tolist() == [0.025] and m.min_distance.tolist() == [0.025]
    assert m.mean_action_magnitude.tolist() == [4.0]
    assert m.saturation.tolist() == [0.5]
    assert m.episode_return.tolist() == [6.0]
    # Impulse during step index 1 (the 2nd step): steps 2 and 3 count, so settling time 2.
    assert m.settling_time.tolist() == [2]

    # A failure keeps its minimum distance; an inactive slot does not accumulate.
    acc = EpisodeAccumulator(1, onset_step=1)
    acc.start(np.array([0]))
    acc.observe(_step(1.0, 0.3, 5.0, 1), np.array([True]), np.array([1.0]))
    acc.observe(_step(9.0, 0.0, 99.0, 1), np.array([False]), np.array([1.0]))
    end = _step(-0.5, 0.4, 1.0, 2, truncated=True)
    acc.observe(end, np.array([True]), np.array([0.0]))
    m = acc.finish(end, np.array([0]), np.array([4]))
    assert m.min_distance.tolist() == [0.3] and m.final_distance.tolist() == [0.4]
    assert m.episode_return.tolist() == [0.5] and m.mean_action_magnitude.tolist() == [3.0]
    assert m.saturation.tolist() == [0.5]
    assert m.settling_time.tolist() == [-1]  # null in the lake

    # Success before the onset: no settling time.
    acc = EpisodeAccumulator(1, onset_step=5)
    acc.start(np.array([0]))
    end = _step(1.0, 0.01, 1.0, 1, success=True)
    acc.observe(end, np.array([True]), np.array([0.0]))
    assert acc.finish(end, np.array([0]), np.array([4])).settling_time.tolist() == [-1]


def _shards(policy, n, scenario, config, seed, cuts, batch_sizes, step_episodes=3):
    parts = [
        run_episodes(
            policy, n, scenario, b - a, seed, episode_start=a, config=config, batch_size=bs, step_episodes=step_episodes
        )
        for (a, b), bs in zip(itertools.pairwise(cuts), batch_sizes)
    ]
    return pa.concat_tables([p.episodes for p in parts]), pa.concat_tables([p.steps for p in parts])


def test_random_policy_rows_do_not_depend_on_batch_size_or_sharding():
    one = run_episodes(RandomPolicy(2, SHORT), 2, "disturbance", 12, 7, config=SHORT, batch_size=12, step_episodes=3)
    episodes, steps = _shards(RandomPolicy(2, SHORT), 2, "disturbance", SHORT, 7, [0, 2, 5, 9, 12], [1, 2, 3, 5])
    assert one.episodes.equals(episodes)
    assert one.steps.equals(steps)
    assert one.episodes.column("episode").to_pylist() == list(range(12))
    assert len(set(one.episodes.column("final_distance").to_pylist())) == 12  # episodes really differ
    other_seed = run_episodes(RandomPolicy(2, SHORT), 2, "disturbance", 12, 8, config=SHORT, batch_size=12)
    assert other_seed.episodes.column("return").to_pylist() != one.episodes.column("return").to_pylist()


@pytest.mark.parametrize("deterministic", [False, True])
def test_checkpoint_rows_do_not_depend_on_batch_size_or_sharding(trained_run, deterministic):
    from softarm.rl.rundir import RunDir

    (_, path), *_ = RunDir(trained_run).checkpoints()
    policy = load_policy(path, deterministic)
    one = run_episodes(policy, 3, "nominal", 10, 0, config=SHORT, batch_size=10, step_episodes=2)
    episodes, steps = _shards(policy, 3, "nominal", SHORT, 0, [0, 1, 4, 10], [1, 2, 4], step_episodes=2)
    assert one.episodes.equals(episodes) and one.steps.equals(steps)
    distances = set(one.episodes.column("final_distance").to_pylist())
    assert len(distances) == (1 if deterministic else 10)
    assert one.episodes.column("deterministic").to_pylist() == [deterministic] * 10


def test_scenario_columns_and_steps_sample():
    config = EnvConfig(task=TaskParams(horizon=300))
    scripted = ScriptedPolicy(4, config)
    dist = run_episodes(scripted, 4, "disturbance", 3, 0, config=config, step_episodes=2)
    rows = dist.episodes.to_pylist()
    onset = config.disturbance.step
    for row in rows:
        assert row["success"] and row["onset_step"] == onset
        assert row["settling_time"] == row["episode_length"] - onset
        assert row["failed_actuator"] is None and row["failure_step"] is None
        assert row["final_distance"] <= config.task.success_radius
        assert row["min_distance"] == pytest.approx(row["final_distance"])
    steps = pl.from_arrow(dist.steps)
    assert steps["episode"].unique().to_list() == [0, 1]
    first = steps.filter(pl.col("episode") == 0)
    assert first["step"].to_list() == list(range(rows[0]["episode_length"] + 1))
    assert first["time_s"].to_list() == pytest.approx([s * config.task.control_dt for s in first["step"]])
    assert first["nodes"].list.len().unique().to_list() == [39]
    assert first["forces"].list.len().unique().to_list() == [12]
    assert first["distance"][-1] == pytest.approx(rows[0]["final_distance"])
    assert first["reward"][0] is None and first["reward"][1:].sum() == pytest.approx(rows[0]["return"])
    last_nodes = np.array(first["nodes"][-1]).reshape(13, 3)
    assert last_nodes[-1] == pytest.approx([first["tip_x"][-1], first["tip_y"][-1], first["tip_z"][-1]])
    assert first["action_magnitude"][1:].mean() == pytest.approx(rows[0]["mean_action_magnitude"])

    fail = run_episodes(scripted, 4, "actuator_failure", 2, 0, config=config).episodes.to_pylist()
    assert [(r["failed_actuator"], r["failure_step"], r["onset_step"]) for r in fail] == [(1, 0, None)] * 2
    nominal = run_episodes(scripted, 4, "nominal", 2, 0, config=config).episodes.to_pylist()
    assert all(r["settling_time"] is None and r["failed_actuator"] is None for r in nominal)


def test_saturation_counts_the_applied_force_components_at_the_box_edge():
    """Random forces are uniform in the box: a fraction 0.01 of components lies within 1 % of f_max.
    The scripted controller at its clip saturates; an actuator failure zeroes (never saturates)."""
    f_max = SHORT.task.f_max
    random = run_episodes(RandomPolicy(2, SHORT), 2, "nominal", 20, 0, config=SHORT).episodes
    saturation = random.column("saturation").to_numpy()
    assert ((saturation >= 0) & (saturation <= 0.2)).all() and 0.002 < saturation.mean() < 0.03
    bang = ConstantPolicy(np.full(6, 10 * f_max))
    ends = run_episodes(bang, 2, "nominal", 2, 0, config=SHORT).episodes.column("saturation").to_numpy()
    assert ends.tolist() == [1.0, 1.0]
    failed = run_episodes(bang, 2, "actuator_failure", 1, 0, config=SHORT).episodes
    length, onset = failed.column("episode_length").to_numpy()[0], SHORT.failure.step
    assert length > onset  # the failure acted: after it, one actuator's 3 of the 6 components are 0
    expected = (onset + (length - onset) * 3 / 6) / length
    assert failed.column("saturation").to_numpy()[0] == pytest.approx(expected)


class ConstantPolicy:
    noise = None

    def __init__(self, action):
        self.action = action

    def act(self, state, noise):
        return np.tile(self.action, (state.shape[0], 1))
