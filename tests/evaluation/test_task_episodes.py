"""Evaluation over the task family: per-episode tasks reproducible and shard-independent, their lake
columns, and the paper's task unchanged."""

import dataclasses
import hashlib

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest

from softarm.config import DisturbanceParams, EnvConfig, FailureParams, TaskParams
from softarm.envs.task import EVALUATION, episode_draws, sample_tasks
from softarm.evaluation.policies import RandomPolicy, ScriptedPolicy
from softarm.evaluation.runner import run_episodes
from softarm.lake.schema import EPISODES, STEPS, check_table

EPISODE_COLUMNS = (
    "episode", "eval_seed", "deterministic", "success", "unstable", "truncated", "episode_length",
    "final_distance", "min_distance", "mean_action_magnitude", "return", "onset_step", "settling_time",
    "failed_actuator", "failure_step", "saturation",
)  # fmt: skip
STEP_COLUMNS = (
    "episode", "eval_seed", "deterministic", "step", "time_s", "tip_x", "tip_y", "tip_z", "distance",
    "reward", "action_magnitude", "forces", "nodes",
)  # fmt: skip
PAPER_RUN_DIGESTS = {
    ("nominal", "scripted"): ("8c09bdc98d3729c4", "284a1030eb771da3"),
    ("nominal", "random"): ("0c63e95c280a6bd4", "345050488db866ee"),
    ("disturbance", "scripted"): ("4d5e762adb5a36ba", "1a44208155bad434"),
    ("disturbance", "random"): ("d2becea90874c3f3", "e4973106c0098177"),
    ("actuator_failure", "scripted"): ("160752ce01d6f0b4", "d8d687a4007b5315"),
    ("actuator_failure", "random"): ("b8d86e65304a61b5", "67bfbf4562bdb361"),
}
"""Digests of the episodes' and steps' columns that existed before the task family, as the code
before it computed them (default config): the paper's tables are made of the same bits."""


def digest(arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()[:16]


def column(table: pa.Table, name: str) -> np.ndarray:
    col = table.column(name).combine_chunks()
    if pa.types.is_list(col.type):
        col = pc.list_flatten(col)
    if col.null_count:
        col = pc.fill_null(col, pa.scalar(-7, col.type) if not pa.types.is_floating(col.type) else -7.0)
    return col.to_numpy(zero_copy_only=False)


@pytest.mark.parametrize("scenario, arch", sorted(PAPER_RUN_DIGESTS))
def test_the_paper_task_evaluates_to_the_same_bits(scenario, arch):
    policy = ScriptedPolicy(4) if arch == "scripted" else RandomPolicy(4)
    result = run_episodes(policy, 4, scenario, 3, 5, step_episodes=1, batch_size=2)
    got = (
        digest([column(result.episodes, c) for c in EPISODE_COLUMNS]),
        digest([column(result.steps, c) for c in STEP_COLUMNS]),
    )
    assert got == PAPER_RUN_DIGESTS[(scenario, arch)]
    # The new columns: the fixed target, no arc angles, no bent start.
    target = np.stack([column(result.episodes, f"target_{a}") for a in "xyz"], axis=1)
    np.testing.assert_array_equal(target, np.tile(TaskParams().target, (3, 1)))
    assert result.episodes.column("target_theta").null_count == 3
    assert result.episodes.column("start_theta").null_count == 3
    assert (result.episodes.column("push_impulse").null_count == 0) == (scenario == "disturbance")


FAMILY = EnvConfig(
    task=TaskParams(target_mode="sampled", start="perturbed", success="hold", hold_steps=10, horizon=80),
    disturbance=DisturbanceParams(step_range=(2, 30), impulse_range=(0.5, 2.0), random_direction=True),
    failure=FailureParams(random_actuator=True, step_range=(0, 20)),
)


@pytest.mark.parametrize("scenario", ["nominal", "disturbance", "actuator_failure"])
def test_episode_i_depends_on_the_seed_and_i_only(scenario):
    policy = RandomPolicy(3, FAMILY)
    whole = run_episodes(policy, 3, scenario, 7, 11, config=FAMILY, batch_size=7, step_episodes=2).episodes
    shards = [
        run_episodes(policy, 3, scenario, b - a, 11, episode_start=a, config=FAMILY, batch_size=size).episodes
        for (a, b), size in (((0, 3), 2), ((3, 7), 3))
    ]
    assert pa.concat_tables(shards).equals(whole)


def test_the_episodes_tasks_are_their_draws_and_shared_across_scenarios_and_policies():
    seed, n = 3, 4
    tables = {
        (scenario, name): run_episodes(policy, n, scenario, 5, seed, config=FAMILY).episodes
        for scenario in ("nominal", "disturbance", "actuator_failure")
        for name, policy in (("scripted", ScriptedPolicy(n, FAMILY)), ("random", RandomPolicy(n, FAMILY)))
    }
    draws = episode_draws(seed, np.arange(5), EVALUATION)
    nominal = sample_tasks(FAMILY, n, "nominal", draws)
    for table in tables.values():
        target = np.stack([column(table, f"target_{a}") for a in "xyz"], axis=1)
        np.testing.assert_array_equal(target, nominal.target)
        np.testing.assert_array_equal(column(table, "target_theta"), nominal.theta)
        np.testing.assert_array_equal(column(table, "start_theta"), nominal.start_theta)
    pushed = sample_tasks(FAMILY, n, "disturbance", draws)
    table = tables[("disturbance", "random")]
    np.testing.assert_array_equal(column(table, "onset_step"), pushed.push_step)
    np.testing.assert_array_equal(column(table, "push_impulse"), pushed.push_impulse)
    np.testing.assert_array_equal(column(table, "push_angle"), pushed.push_angle)
    failed = sample_tasks(FAMILY, n, "actuator_failure", draws)
    table = tables[("actuator_failure", "scripted")]
    np.testing.assert_array_equal(column(table, "failed_actuator"), failed.failed_actuator)
    np.testing.assert_array_equal(column(table, "failure_step"), failed.failure_step)


def test_hold_and_tracking_metrics_agree_with_the_recorded_steps():
    config = dataclasses.replace(FAMILY, task=dataclasses.replace(FAMILY.task, horizon=400))
    result = run_episodes(ScriptedPolicy(8, config), 8, "nominal", 4, 0, config=config, step_episodes=4)
    episodes, steps = result.episodes.to_pylist(), result.steps.to_pylist()
    assert any(e["success"] for e in episodes)
    for e in episodes:
        mine = [s for s in steps if s["episode"] == e["episode"] and s["step"] > 0]
        assert len(mine) == e["episode_length"]
        distance = np.array([s["distance"] for s in mine])
        assert e["mean_distance"] == pytest.approx(distance.mean(), rel=1e-12)
        assert e["within_fraction"] == pytest.approx((distance <= config.task.success_radius).mean(), rel=1e-12)
        if e["success"]:  # within the radius for the last hold_steps steps, not the one before
            assert e["settle_step"] == e["episode_length"] - config.task.hold_steps + 1
            assert (distance[-config.task.hold_steps :] <= 0.03).all() and distance[-config.task.hold_steps - 1] > 0.03
        else:
            assert e["settle_step"] is None
        assert {(s["target_x"], s["target_y"], s["target_z"]) for s in mine} == {
            (e["target_x"], e["target_y"], e["target_z"])
        }


def test_files_written_before_the_task_columns_read_them_as_nulls():
    result = run_episodes(RandomPolicy(2), 2, "nominal", 2, 0, config=EnvConfig(task=TaskParams(horizon=5)))
    new = ("target_x", "target_theta", "push_impulse", "settle_step", "mean_distance", "within_fraction")
    old = result.episodes.drop_columns(list(new))
    read = check_table(EPISODES, old)
    assert all(read.column(name).null_count == 2 for name in new)
    assert "target_x" in STEPS.added and "settle_step" in EPISODES.added
