"""An evaluation's rows as the lake's ``episodes`` and ``steps`` tables, and its shard files.

The evaluator (:mod:`softarm.evaluation.runner`) fills the typed batches below with numpy
arrays; this module alone turns them into Arrow tables of the lake's schemas and writes them.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import pyarrow as pa

from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES, STEPS, check_table


class EpisodeRows(NamedTuple):
    """E finished episodes, sorted by episode index. Arrays are [E]."""

    episode: np.ndarray
    success: np.ndarray
    unstable: np.ndarray
    truncated: np.ndarray
    episode_length: np.ndarray
    """Control steps of the episode (int64)."""
    final_distance: np.ndarray
    """Tip-target distance at the end [m]."""
    min_distance: np.ndarray
    mean_action_magnitude: np.ndarray
    """Mean over the episode's steps of the joint force norm [N]."""
    episode_return: np.ndarray
    """Undiscounted team-reward return (the lake's ``return`` column)."""
    settling_time: np.ndarray | None
    """Control steps from the disturbance onset to success, -1 where undefined; None outside the
    disturbance scenario."""
    saturation: np.ndarray
    """Fraction of the episode's applied force components at the box's edge, |f| >= 0.99 f_max."""
    tasks: EpisodeTaskRows | None = None
    """The episodes' own task and its metrics; None: their columns are nulls, and the onset and
    failure columns come from :func:`episodes_table`'s arguments."""


class EpisodeTaskRows(NamedTuple):
    """What each of E episodes aimed at and suffered (softarm.envs.task), and its tracking metrics.
    Arrays [E] unless noted; NaN / -1 where a value does not apply (a null in the lake)."""

    target: np.ndarray
    """[E, 3] target at the start [m]."""
    target_theta: np.ndarray
    target_phi: np.ndarray
    start_theta: np.ndarray
    start_phi: np.ndarray
    onset_step: np.ndarray
    """Control step of the push (int64)."""
    push_impulse: np.ndarray
    push_angle: np.ndarray
    failed_actuator: np.ndarray
    failure_step: np.ndarray
    settle_step: np.ndarray
    """Step the tip entered the ball for the stay that succeeded (int64)."""
    mean_distance: np.ndarray
    within_fraction: np.ndarray


class StepRows(NamedTuple):
    """R recorded control steps (n sections, n_elements + 1 nodes), in any order. Arrays are [R] unless noted."""

    episode: np.ndarray
    step: np.ndarray
    """Control step (0: the rest state before the first action)."""
    tip: np.ndarray
    """[R, 3] tip position [m]."""
    distance: np.ndarray
    """Tip-target distance [m]."""
    reward: np.ndarray
    """Team reward of the step; NaN (a null in the lake) at step 0."""
    action_magnitude: np.ndarray
    """Joint applied force norm [N] (0 at step 0)."""
    forces: np.ndarray
    """[R, 3n] applied forces [N]."""
    nodes: np.ndarray
    """[R, 3 (n_elements + 1)] node positions [m]."""
    target: np.ndarray | None = None
    """[R, 3] target at the step [m]; None: nulls."""


def episodes_table(
    rows: EpisodeRows,
    eval_seed: int,
    deterministic: bool,
    onset_step: int | None,
    failed_actuator: int | None,
    failure_step: int,
) -> pa.Table:
    """The ``episodes`` table of ``rows``; ``onset_step`` / ``failed_actuator`` are None (null)
    outside their scenario."""
    count = rows.episode.size

    def constant(value: int | None) -> pa.Array:
        return pa.array(np.full(count, value or 0), pa.int64(), mask=np.full(count, value is None))

    settling = rows.settling_time
    own = {} if rows.tasks is None else _task_columns(rows.tasks)
    return check_table(
        EPISODES,
        pa.table(
            {
                "episode": pa.array(rows.episode, pa.int64()),
                "eval_seed": pa.array(np.full(count, eval_seed), pa.int64()),
                "deterministic": pa.array(np.full(count, deterministic), pa.bool_()),
                "success": pa.array(rows.success),
                "unstable": pa.array(rows.unstable),
                "truncated": pa.array(rows.truncated),
                "episode_length": pa.array(rows.episode_length),
                "final_distance": pa.array(rows.final_distance),
                "min_distance": pa.array(rows.min_distance),
                "mean_action_magnitude": pa.array(rows.mean_action_magnitude),
                "return": pa.array(rows.episode_return),
                "onset_step": constant(onset_step),
                "settling_time": (
                    pa.nulls(count, pa.int64())
                    if settling is None
                    else pa.array(settling, type=pa.int64(), mask=settling < 0)
                ),
                "failed_actuator": constant(failed_actuator),
                "failure_step": constant(None if failed_actuator is None else failure_step),
                "saturation": pa.array(rows.saturation, pa.float64()),
            }
            | own
        ),
    )


def _task_columns(tasks: EpisodeTaskRows) -> dict[str, pa.Array]:
    """The episodes table's columns of ``tasks`` (NaN and negative values as nulls)."""

    def real(values: np.ndarray) -> pa.Array:
        return pa.array(values, pa.float64(), mask=np.isnan(values))

    def integer(values: np.ndarray) -> pa.Array:
        return pa.array(values, pa.int64(), mask=values < 0)

    return {
        "target_x": real(tasks.target[:, 0]),
        "target_y": real(tasks.target[:, 1]),
        "target_z": real(tasks.target[:, 2]),
        "target_theta": real(tasks.target_theta),
        "target_phi": real(tasks.target_phi),
        "start_theta": real(tasks.start_theta),
        "start_phi": real(tasks.start_phi),
        "onset_step": integer(tasks.onset_step),
        "push_impulse": real(tasks.push_impulse),
        "push_angle": real(tasks.push_angle),
        "failed_actuator": integer(tasks.failed_actuator),
        "failure_step": integer(tasks.failure_step),
        "settle_step": integer(tasks.settle_step),
        "mean_distance": real(tasks.mean_distance),
        "within_fraction": real(tasks.within_fraction),
    }


def steps_table(rows: StepRows | None, eval_seed: int, deterministic: bool, control_dt: float) -> pa.Table:
    """The ``steps`` table of ``rows`` sorted by (episode, step); empty when ``rows`` is None."""
    if rows is None:
        return STEPS.schema.empty_table()
    order = np.lexsort((rows.step, rows.episode))
    count = order.size

    def lists(values: np.ndarray) -> pa.Array:
        values = values[order]
        return pa.ListArray.from_arrays(
            np.arange(0, values.size + 1, values.shape[1], dtype=np.int32), pa.array(values.ravel(), pa.float64())
        )

    step = rows.step[order]
    reward = rows.reward[order]
    return check_table(
        STEPS,
        pa.table(
            {
                "episode": pa.array(rows.episode[order], pa.int64()),
                "eval_seed": pa.array(np.full(count, eval_seed), pa.int64()),
                "deterministic": pa.array(np.full(count, deterministic), pa.bool_()),
                "step": pa.array(step, pa.int64()),
                "time_s": pa.array(step * control_dt, pa.float64()),
                "tip_x": pa.array(rows.tip[order, 0]),
                "tip_y": pa.array(rows.tip[order, 1]),
                "tip_z": pa.array(rows.tip[order, 2]),
                "distance": pa.array(rows.distance[order]),
                "reward": pa.array(reward, pa.float64(), mask=np.isnan(reward)),
                "action_magnitude": pa.array(rows.action_magnitude[order].astype(np.float64)),
                "forces": lists(rows.forces),
                "nodes": lists(rows.nodes),
            }
            | (
                {}
                if rows.target is None
                else {f"target_{axis}": pa.array(rows.target[order, i]) for i, axis in enumerate("xyz")}
            )
        ),
    )


def part_name(episode_start: int, episodes: int, eval_seed: int, deterministic: bool) -> str:
    """File name of one evaluation shard: its episode range, evaluation seed and action mode."""
    mode = "-mean" if deterministic else ""
    return f"part-{episode_start:06d}-{episode_start + episodes - 1:06d}-seed{eval_seed}{mode}.parquet"


def write_evaluation(
    root: str | Path,
    episodes: pa.Table,
    steps: pa.Table,
    cell: dict[str, object],
    episode_start: int,
    count: int,
    eval_seed: int,
) -> dict[str, str]:
    """Write one shard (``count`` episodes from ``episode_start``) under partition ``cell``; returns the paths by table.

    The steps file goes first: an episodes file in the lake implies its steps are there.
    """
    deterministic = bool(episodes.column("deterministic")[0].as_py())
    name = part_name(episode_start, count, eval_seed, deterministic)
    paths = {}
    if steps.num_rows:
        paths["steps"] = str(write_table(root, STEPS, cell, name, steps))
    paths["episodes"] = str(write_table(root, EPISODES, cell, name, episodes))
    return paths
