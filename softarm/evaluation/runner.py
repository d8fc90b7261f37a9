"""The episode runner: B episodes at a time on one :class:`~softarm.envs.core.ArmBatch` (the paper's III.C-D).

The batch runs with ``autoreset=False``; a slot whose episode ends starts the next episode index,
so the block stays full. Episode ``i`` depends only on (policy, scenario, seed, i): the env is
deterministic given the actions, and the only randomness is the policy's action noise, drawn from
the stream of (seed, i) (:mod:`softarm.streams`), and, where the config draws them, the
episode's own target, start, push and failure, drawn from its task stream (seed, i)
(:func:`softarm.envs.task.episode_draws`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from softarm import streams
from softarm.config import EnvConfig
from softarm.envs import task as tasks_
from softarm.envs.core import ArmBatch, StepResult, check_n_sections, check_scenario
from softarm.envs.observations import split_state
from softarm.evaluation.policies import Controller
from softarm.lake.evaluation import EpisodeRows, EpisodeTaskRows, StepRows, episodes_table, steps_table

SATURATED = 0.99
"""A force component counts as saturated at |f| >= SATURATED * f_max (tanh never reaches 1)."""


class EpisodeAccumulator:
    """Per-slot running metrics of the episodes in B slots; pure numpy, no env.

    ``onset_step`` is the 0-based control step during which the disturbance acts (None
    outside the disturbance scenario; per slot, set by :meth:`start`, where episodes draw it).
    An episode whose step count reaches L has seen the impulse when L > onset_step; its settling
    time is L - onset_step control steps (the impulse step counts as the first), defined only for
    a success after the onset. ``success_radius`` counts the steps within it; ``hold_steps`` (1:
    ``reach``) dates a success's arrival, the settle step, L - hold_steps + 1.
    """

    def __init__(
        self,
        num_slots: int,
        onset_step: int | None = None,
        success_radius: float = 0.0,
        hold_steps: int = 1,
    ) -> None:
        self.onset_step = None if onset_step is None else np.full(num_slots, onset_step, dtype=np.int64)
        self.success_radius = success_radius
        self.hold_steps = hold_steps
        self.ret = np.zeros(num_slots)
        self.action_sum = np.zeros(num_slots)
        self.saturated_sum = np.zeros(num_slots)
        self.min_distance = np.full(num_slots, np.inf)
        self.distance_sum = np.zeros(num_slots)
        self.within_sum = np.zeros(num_slots)

    def start(self, slots: np.ndarray, onset_step: np.ndarray | None = None) -> None:
        self.ret[slots] = 0.0
        self.action_sum[slots] = 0.0
        self.saturated_sum[slots] = 0.0
        self.min_distance[slots] = np.inf
        self.distance_sum[slots] = 0.0
        self.within_sum[slots] = 0.0
        if onset_step is not None and self.onset_step is not None:
            self.onset_step[slots] = onset_step

    def observe(self, result: StepResult, active: np.ndarray, saturated: np.ndarray) -> None:
        """Add one step of ``result`` to the slots where ``active`` (bool [B]) holds; ``saturated``
        [B] is the step's fraction of saturated force components."""
        self.ret += np.where(active, result.reward, 0.0)
        self.saturated_sum += np.where(active, saturated, 0.0)
        self.action_sum += np.where(active, result.action_norm, 0.0)
        self.min_distance = np.where(active, np.minimum(self.min_distance, result.tip_distance), self.min_distance)
        self.distance_sum += np.where(active, result.tip_distance, 0.0)
        within = (result.tip_distance <= self.success_radius) & ~result.unstable
        self.within_sum += (active & within).astype(np.float64)

    def finish(self, result: StepResult, slots: np.ndarray, episodes: np.ndarray) -> EpisodeRows:
        """Rows of the episodes ``episodes`` [len(slots)] that ended in ``result`` at ``slots``."""
        length = result.episode_step[slots].astype(np.int64)
        success = result.success[slots].astype(bool)
        settling: np.ndarray | None = None
        if self.onset_step is not None:
            onset = self.onset_step[slots]
            settling = np.where(success & (length > onset), length - onset, -1)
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

    def task_rows(self, result: StepResult, slots: np.ndarray, tasks: tasks_.EpisodeTasks) -> EpisodeTaskRows:
        """The task columns of the episodes that ended in ``result`` at ``slots``, whose parameters
        are ``tasks`` (those of the slots, taken before they start another episode)."""
        length = result.episode_step[slots].astype(np.int64)
        success = result.success[slots].astype(bool)
        return EpisodeTaskRows(
            target=tasks.target,
            target_theta=tasks.theta,
            target_phi=tasks.phi,
            start_theta=tasks.start_theta,
            start_phi=tasks.start_phi,
            onset_step=tasks.push_step,
            push_impulse=tasks.push_impulse,
            push_angle=tasks.push_angle,
            failed_actuator=tasks.failed_actuator,
            failure_step=tasks.failure_step,
            settle_step=np.where(success, length - self.hold_steps + 1, -1),
            mean_distance=self.distance_sum[slots] / length,
            within_fraction=self.within_sum[slots] / length,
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
    """One ``cls`` batch of the field-wise concatenation of ``batches`` (None fields stay None, a
    field that is itself a batch of arrays is concatenated field-wise)."""
    return cls(
        *(
            None
            if parts[0] is None
            else _concatenate(parts, type(parts[0]))
            if isinstance(parts[0], tuple)
            else np.concatenate(parts)
            for parts in zip(*batches)
        )
    )


def _take(batch, rows: np.ndarray):
    """``batch`` (a NamedTuple of arrays, fields possibly None or batches) at ``rows``."""
    return type(batch)(*(None if c is None else _take(c, rows) if isinstance(c, tuple) else c[rows] for c in batch))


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
    task = config.task
    acc = EpisodeAccumulator(
        slots_n,
        int(env.tasks.push_step[0]) if scenario == "disturbance" else None,
        success_radius=task.success_radius,
        hold_steps=task.hold_steps if task.success == "hold" else 1,
    )
    dim = env.action_dim
    slot_episode = np.full(slots_n, -1, dtype=np.int64)
    keys = np.zeros((slots_n, 2), dtype=np.uint64)
    slot_step = np.zeros(slots_n, dtype=np.int64)  # control steps of each slot's episode: the noise counter
    end = episode_start + episodes
    next_episode = episode_start
    finished: list[EpisodeRows] = []
    step_rows: list[StepRows] = []

    def record(
        slots: np.ndarray,
        step: np.ndarray,
        reward: np.ndarray,
        action: np.ndarray,
        state: np.ndarray,
        distance: np.ndarray,
        nodes: np.ndarray,
    ) -> None:
        p, f, g = split_state(state, n)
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
                target=g.copy(),
            )
        )

    def assign(slots: np.ndarray) -> None:
        nonlocal next_episode
        take = slots[: max(0, min(len(slots), end - next_episode))]
        slot_episode[slots] = -1
        slot_step[slots] = 0
        if env.draws:  # the episode's own parameters; an idle slot rests in any (the middle draws)
            idle = slots[take.size :]
            if idle.size:
                env.reset_arms(idle, np.full((idle.size, tasks_.N_DRAWS), 0.5))
        if take.size:
            new = np.arange(next_episode, next_episode + take.size)
            next_episode += take.size
            slot_episode[take] = new
            keys[take] = streams.episode_keys(seed, new)
            if env.draws:
                env.reset_arms(take, tasks_.episode_draws(seed, new, tasks_.EVALUATION))
            acc.start(take, env.tasks.push_step[take])
            rec = take[new < step_episodes]
            if rec.size:  # the state the episode starts from
                zeros = np.zeros(rec.size)
                record(
                    rec,
                    zeros,
                    np.full(rec.size, np.nan),
                    zeros,
                    env.state()[rec],
                    env.tip_distance[rec],
                    env.sim.positions[rec].reshape(rec.size, -1),
                )

    assign(np.arange(slots_n))
    control_steps = 0
    while True:
        active = slot_episode >= 0
        if not active.any():
            break
        actions = np.asarray(
            policy.act(env.state(), streams.draw(policy.noise, keys, slot_step, dim)), dtype=np.float64
        )
        actions[~active] = 0.0
        result = env.step(actions)
        # env.f: the forces this step applied (clipped, a failed actuator at 0), as the state holds them
        saturated = (np.abs(env.f) >= SATURATED * config.task.f_max).reshape(slots_n, -1).mean(axis=1)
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
            rows = acc.finish(result, done, slot_episode[done].copy())
            finished.append(rows._replace(tasks=acc.task_rows(result, done, env.tasks.take(done))))
            if not env.draws:
                env.reset_arms(done)
            assign(done)
            if progress is not None:
                progress(done.size)

    deterministic = policy.noise is None
    rows = _concatenate(finished, EpisodeRows)
    rows = _take(rows, np.argsort(rows.episode, kind="stable"))
    return EvalResult(
        episodes=episodes_table(
            rows, seed, deterministic, env.disturbance_step, env.failed_actuator, config.failure.step
        ),
        steps=steps_table(
            _concatenate(step_rows, StepRows) if step_rows else None, seed, deterministic, config.task.control_dt
        ),
        control_steps=control_steps,
    )
