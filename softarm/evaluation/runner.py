"""The episode runner: B episodes at a time on one :class:`~softarm.envs.core.ArmBatch` (the paper's III.C-D).

The batch runs with ``autoreset=False``; a slot whose episode ends is put at rest and takes the
next episode index, so the block stays full. Episode ``i`` depends only on (policy, scenario,
seed, i): the env is deterministic given the actions and every episode starts at rest, and the
only randomness is the policy's action noise, drawn from the stream of (seed, i)
(:mod:`softarm.evaluation.noise`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from softarm.config import EnvConfig
from softarm.envs.core import ArmBatch, StepResult, check_n_sections, check_scenario, split_state
from softarm.evaluation import noise
from softarm.evaluation.policies import Controller
from softarm.lake.evaluation import EpisodeRows, StepRows, episodes_table, steps_table

SATURATED = 0.99
"""A force component counts as saturated at |f| >= SATURATED * f_max (tanh never reaches 1)."""


class EpisodeAccumulator:
    """Per-slot running metrics of the episodes in B slots; pure numpy, no env.

    ``onset_step`` is the 0-based control step during which the disturbance acts (None
    outside the disturbance scenario). An episode whose step count reaches L has seen
    the impulse when L > onset_step; its settling time is L - onset_step control steps
    (the impulse step counts as the first), defined only for a success after the onset.
    """

    def __init__(self, num_slots: int, onset_step: int | None = None) -> None:
        self.onset_step = onset_step
        self.ret = np.zeros(num_slots)
        self.action_sum = np.zeros(num_slots)
        self.saturated_sum = np.zeros(num_slots)
        self.min_distance = np.full(num_slots, np.inf)

    def start(self, slots: np.ndarray) -> None:
        self.ret[slots] = 0.0
        self.action_sum[slots] = 0.0
        self.saturated_sum[slots] = 0.0
        self.min_distance[slots] = np.inf

    def observe(self, result: StepResult, active: np.ndarray, saturated: np.ndarray) -> None:
        """Add one step of ``result`` to the slots where ``active`` (bool [B]) holds; ``saturated``
        [B] is the step's fraction of saturated force components."""
        self.ret += np.where(active, result.reward, 0.0)
        self.saturated_sum += np.where(active, saturated, 0.0)
        self.action_sum += np.where(active, result.action_norm, 0.0)
        self.min_distance = np.where(active, np.minimum(self.min_distance, result.tip_distance), self.min_distance)

    def finish(self, result: StepResult, slots: np.ndarray, episodes: np.ndarray) -> EpisodeRows:
        """Rows of the episodes ``episodes`` [len(slots)] that ended in ``result`` at ``slots``."""
        length = result.episode_step[slots].astype(np.int64)
        success = result.success[slots].astype(bool)
        settling: np.ndarray | None = None
        if self.onset_step is not None:
            settling = np.where(success & (length > self.onset_step), length - self.onset_step, -1)
        return EpisodeRows(
            episode=episodes,
            success=success,
            unstable=result.unstable[slots].astype(bool),
            truncated=result.truncated[slots].astype(bool),
            episode_length=length,
            final_distance=result.tip_distance[slots].astype(np.float64),
            min_distance=self.min_distance[slots].copy(),
            mean_action_magnitude=self.action_sum[slots] / length,
            episode_return=self.ret[slots].copy(),
            settling_time=settling,
            saturation=self.saturated_sum[slots] / length,
        )


@dataclass(frozen=True)
class EvalResult:
    episodes: pa.Table
    """Rows of the lake's episodes table, sorted by episode."""
    steps: pa.Table
    """Rows of the lake's steps table (possibly empty), sorted by (episode, step)."""
    control_steps: int
    """Control steps simulated for episodes (idle slots excluded)."""


def _concatenate(batches: list, cls):
    """One ``cls`` batch of the field-wise concatenation of ``batches`` (None fields stay None)."""
    return cls(*(None if parts[0] is None else np.concatenate(parts) for parts in zip(*batches)))


def run_episodes(
    policy: Controller,
    n_sections: int,
    scenario: str,
    episodes: int,
    seed: int,
    episode_start: int = 0,
    config: EnvConfig | None = None,
    step_episodes: int = 0,
    batch_size: int = 1000,
    progress: Callable[[int], None] | None = None,
) -> EvalResult:
    """Evaluate episodes ``episode_start .. episode_start + episodes - 1`` of ``policy``.

    Steps are recorded for the episodes whose index is below ``step_episodes`` (the first
    of the cell, whatever the sharding). ``progress(k)`` is called with the number of
    episodes that just ended.
    """
    n = check_n_sections(n_sections)
    check_scenario(scenario)
    for name, value, low in (
        ("episodes", episodes, 1),
        ("episode_start", episode_start, 0),
        ("batch_size", batch_size, 1),
        ("step_episodes", step_episodes, 0),
    ):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    config = config or EnvConfig()
    slots_n = min(batch_size, episodes)
    env = ArmBatch(n, slots_n, scenario, config, autoreset=False)
    env.reset()
    acc = EpisodeAccumulator(slots_n, env.disturbance_step)
    dim = env.action_dim
    slot_episode = np.full(slots_n, -1, dtype=np.int64)
    keys = np.zeros((slots_n, 2), dtype=np.uint64)
    slot_step = np.zeros(slots_n, dtype=np.int64)  # control steps of each slot's episode: the noise counter
    end = episode_start + episodes
    next_episode = episode_start
    finished: list[EpisodeRows] = []
    step_rows: list[StepRows] = []
    rest_nodes = env.rest_positions.reshape(-1)

    def record(
        slots: np.ndarray,
        step: np.ndarray,
        reward: np.ndarray,
        action: np.ndarray,
        state: np.ndarray,
        distance: np.ndarray,
        nodes: np.ndarray,
    ) -> None:
        p, f, _ = split_state(state, n)
        step_rows.append(
            StepRows(
                episode=slot_episode[slots].copy(),
                step=step.astype(np.int64),
                tip=p[:, -1],
                distance=distance,
                reward=reward,
                action_magnitude=action,
                forces=f.reshape(len(slots), -1),
                nodes=nodes,
            )
        )

    def assign(slots: np.ndarray) -> None:
        nonlocal next_episode
        take = slots[: max(0, min(len(slots), end - next_episode))]
        slot_episode[slots] = -1
        slot_step[slots] = 0
        if take.size:
            new = np.arange(next_episode, next_episode + take.size)
            next_episode += take.size
            slot_episode[take] = new
            keys[take] = noise.episode_keys(seed, new)
            acc.start(take)
            rec = take[new < step_episodes]
            if rec.size:  # the rest state the episode starts from
                zeros = np.zeros(rec.size)
                record(
                    rec,
                    zeros,
                    np.full(rec.size, np.nan),
                    zeros,
                    env.state()[rec],
                    np.full(rec.size, env.rest_tip_distance),
                    np.tile(rest_nodes, (rec.size, 1)),
                )

    assign(np.arange(slots_n))
    control_steps = 0
    while True:
        active = slot_episode >= 0
        if not active.any():
            break
        actions = np.asarray(policy.act(env.state(), noise.draw(policy.noise, keys, slot_step, dim)), dtype=np.float64)
        actions[~active] = 0.0
        applied = env.applied_forces(actions)
        saturated = (np.abs(applied) >= SATURATED * config.task.f_max).reshape(slots_n, -1).mean(axis=1)
        result = env.step(actions)
        slot_step = result.episode_step.copy()
        control_steps += int(active.sum())
        acc.observe(result, active, saturated)
        rec = np.flatnonzero(active & (slot_episode < step_episodes))
        if rec.size:
            record(
                rec,
                result.episode_step[rec],
                result.reward[rec],
                result.action_norm[rec],
                result.state[rec],
                result.tip_distance[rec],
                result.positions[rec].reshape(rec.size, -1),
            )
        done = np.flatnonzero(active & (result.terminated | result.truncated))
        if done.size:
            finished.append(acc.finish(result, done, slot_episode[done].copy()))
            env.reset_arms(done)
            assign(done)
            if progress is not None:
                progress(done.size)

    deterministic = policy.noise is None
    rows = _concatenate(finished, EpisodeRows)
    order = np.argsort(rows.episode, kind="stable")
    rows = EpisodeRows(*(None if column is None else column[order] for column in rows))
    return EvalResult(
        episodes=episodes_table(
            rows, seed, deterministic, env.disturbance_step, env.failed_actuator, config.failure.step
        ),
        steps=steps_table(
            _concatenate(step_rows, StepRows) if step_rows else None, seed, deterministic, config.task.control_dt
        ),
        control_steps=control_steps,
    )
