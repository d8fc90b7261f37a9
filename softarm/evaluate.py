"""Batched, reproducible evaluation of a controller over many episodes (the paper's III.C-D).

Episodes run B at a time on one :class:`~softarm.envs.core.ArmBatch` (``autoreset=False``);
a slot whose episode ends is put at rest and takes the next episode index, so the block
stays full. Episode ``i`` depends only on (policy, scenario, seed, i):

- the env is deterministic given the actions and every episode starts at rest;
- the only randomness is the policy's action noise, drawn from a stream keyed by
  (seed, i): at the episode's start ``SeedSequence(seed, spawn_key=(i,))`` gives a 128-bit
  key, and the noise of control step t, component k is a counter-based hash of
  (key, t, k). No state is shared between rows, so neither the batch size nor the
  sharding of the episode range changes any row.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
import pyarrow as pa
from scipy.special import ndtri

from softarm.config import EnvConfig
from softarm.envs.core import ArmBatch, StepResult, check_n_sections, check_scenario
from softarm.lake.schema import EPISODES, STEPS, check_table

# splitmix64 constants (Steele, Lea and Flood 2014).
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser, elementwise on uint64 arrays (wrapping arithmetic)."""
    x = (x ^ (x >> np.uint64(30))) * _M1
    x = (x ^ (x >> np.uint64(27))) * _M2
    return x ^ (x >> np.uint64(31))


def episode_keys(seed: int, episodes: np.ndarray) -> np.ndarray:
    """[E, 2] uint64 noise keys of episode indices ``episodes`` under ``seed``."""
    return np.stack(
        [np.random.SeedSequence(seed, spawn_key=(int(i),)).generate_state(2, np.uint64) for i in episodes]
    ).reshape(-1, 2)


def counter_uniform(keys: np.ndarray, steps: np.ndarray, dim: int) -> np.ndarray:
    """[B, dim] uniforms in (0, 1) for rows with ``keys`` [B, 2] at control steps ``steps`` [B]."""
    h = _mix(keys[:, 0] ^ _mix(keys[:, 1] + _GOLDEN * (steps.astype(np.uint64) + np.uint64(1))))
    bits = _mix(h[:, None] + _GOLDEN * np.arange(1, dim + 1, dtype=np.uint64)[None, :])
    return ((bits >> np.uint64(11)).astype(np.float64) + 0.5) / float(1 << 53)


def counter_normal(keys: np.ndarray, steps: np.ndarray, dim: int) -> np.ndarray:
    """[B, dim] standard normals (inverse CDF of :func:`counter_uniform`)."""
    return ndtri(counter_uniform(keys, steps, dim))


class EvalPolicy(Protocol):
    """What the evaluator runs: joint actions from states and per-row noise."""

    noise: str | None
    """"uniform", "normal" or None (deterministic): the kind of noise ``act`` takes."""

    def act(self, state: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """Actions [B, 3n] (N) for states [B, 6n+3] and noise [B, 3n] (None when ``noise`` is None)."""


class RandomBaseline:
    """Each force component uniform in [-f_max, f_max] (softarm.policies.RandomPolicy), per-row streams."""

    noise = "uniform"

    def __init__(self, config: EnvConfig) -> None:
        self.f_max = config.task.f_max

    def act(self, state: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        return self.f_max * (2.0 * noise - 1.0)


class DeterministicBaseline:
    """A noise-free state -> action policy such as softarm.policies.ScriptedPolicy."""

    noise = None

    def __init__(self, policy: Callable[[np.ndarray], np.ndarray]) -> None:
        self.policy = policy

    def act(self, state: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        return self.policy(state)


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
        self.min_distance = np.full(num_slots, np.inf)

    def start(self, slots: np.ndarray) -> None:
        self.ret[slots] = 0.0
        self.action_sum[slots] = 0.0
        self.min_distance[slots] = np.inf

    def observe(self, result: StepResult, active: np.ndarray) -> None:
        """Add one step of ``result`` to the slots where ``active`` (bool [B]) holds."""
        self.ret += np.where(active, result.reward, 0.0)
        self.action_sum += np.where(active, result.action_norm, 0.0)
        self.min_distance = np.where(active, np.minimum(self.min_distance, result.tip_distance), self.min_distance)

    def finish(self, result: StepResult, slots: np.ndarray) -> dict[str, np.ndarray]:
        """Metrics [len(slots)] of the episodes that ended in ``result`` at ``slots``."""
        length = result.episode_step[slots].astype(np.int64)
        success = result.success[slots].astype(bool)
        settling: np.ndarray | None = None
        if self.onset_step is not None:
            settling = np.where(success & (length > self.onset_step), length - self.onset_step, -1)
        return {
            "success": success,
            "unstable": result.unstable[slots].astype(bool),
            "truncated": result.truncated[slots].astype(bool),
            "episode_length": length,
            "final_distance": result.tip_distance[slots].astype(np.float64),
            "min_distance": self.min_distance[slots].copy(),
            "mean_action_magnitude": self.action_sum[slots] / length,
            "return": self.ret[slots].copy(),
            "settling_time": settling,
        }


@dataclass(frozen=True)
class EvalResult:
    episodes: pa.Table
    """Rows of the lake's episodes table, sorted by episode."""
    steps: pa.Table
    """Rows of the lake's steps table (possibly empty), sorted by (episode, step)."""
    control_steps: int
    """Control steps simulated for episodes (idle slots excluded)."""


def _nullable(values: np.ndarray | None, count: int) -> pa.Array:
    if values is None:
        return pa.nulls(count, pa.int64())
    return pa.array(values, type=pa.int64(), mask=values < 0)


def run_episodes(
    policy: EvalPolicy,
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
    for name, value, low in (("episodes", episodes, 1), ("episode_start", episode_start, 0),
                             ("batch_size", batch_size, 1), ("step_episodes", step_episodes, 0)):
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
    end = episode_start + episodes
    next_episode = episode_start
    finished: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
    step_rows: list[dict[str, np.ndarray]] = []
    control_dt = config.task.control_dt
    control_steps = 0

    def record(slots: np.ndarray, step: np.ndarray, reward: np.ndarray | None, action: np.ndarray) -> None:
        positions = env.sim.positions[slots]
        tip = env.p[slots, -1]
        step_rows.append({
            "episode": slot_episode[slots].copy(),
            "step": step.astype(np.int64),
            "tip": tip,
            "distance": env.d[slots, -1].copy(),
            "reward": reward,
            "action_magnitude": action,
            "forces": env.f[slots].reshape(len(slots), -1).copy(),
            "nodes": positions.reshape(len(slots), -1),
        })

    def assign(slots: np.ndarray) -> None:
        nonlocal next_episode
        take = slots[: max(0, min(len(slots), end - next_episode))]
        slot_episode[slots] = -1
        if take.size:
            new = np.arange(next_episode, next_episode + take.size)
            next_episode += take.size
            slot_episode[take] = new
            keys[take] = episode_keys(seed, new)
            acc.start(take)
            rec = take[new < step_episodes]
            if rec.size:
                record(rec, np.zeros(rec.size), None, np.zeros(rec.size))

    assign(np.arange(slots_n))
    while True:
        active = slot_episode >= 0
        if not active.any():
            break
        state = env.state()
        noise = None
        if policy.noise == "uniform":
            noise = counter_uniform(keys, env.t, dim)
        elif policy.noise == "normal":
            noise = counter_normal(keys, env.t, dim)
        actions = np.asarray(policy.act(state, noise), dtype=np.float64)
        actions[~active] = 0.0
        result = env.step(actions)
        control_steps += int(active.sum())
        acc.observe(result, active)
        rec = np.flatnonzero(active & (slot_episode < step_episodes))
        if rec.size:
            record(rec, result.episode_step[rec], result.reward[rec], result.action_norm[rec])
        done = np.flatnonzero(active & (result.terminated | result.truncated))
        if done.size:
            finished.append((slot_episode[done].copy(), acc.finish(result, done)))
            env.reset_arms(done)
            assign(done)
            if progress is not None:
                progress(done.size)

    deterministic = policy.noise is None
    return EvalResult(
        episodes=_episode_table(finished, env, seed, deterministic),
        steps=_steps_table(step_rows, seed, deterministic, control_dt),
        control_steps=control_steps,
    )


def _episode_table(finished, env: ArmBatch, seed: int, deterministic: bool) -> pa.Table:
    index = np.concatenate([e for e, _ in finished])
    order = np.argsort(index, kind="stable")
    count = index.size
    cols = {k: np.concatenate([m[k] for _, m in finished])[order] for k in finished[0][1] if k != "settling_time"}
    settling = None
    if env.disturbance_step is not None:
        settling = np.concatenate([m["settling_time"] for _, m in finished])[order]
    failure = env.failed_actuator is not None
    columns = {
        "episode": pa.array(index[order], pa.int64()),
        "eval_seed": pa.array(np.full(count, seed), pa.int64()),
        "deterministic": pa.array(np.full(count, deterministic), pa.bool_()),
        **{k: pa.array(v) for k, v in cols.items()},
        "onset_step": pa.array(np.full(count, env.disturbance_step if settling is not None else 0), pa.int64(),
                               mask=np.full(count, settling is None)),
        "settling_time": _nullable(settling, count),
        "failed_actuator": pa.array(np.full(count, env.failed_actuator or 0), pa.int64(), mask=np.full(count, not failure)),
        "failure_step": pa.array(np.full(count, env.config.failure.step), pa.int64(), mask=np.full(count, not failure)),
    }
    return check_table(EPISODES, pa.table(columns))


def _steps_table(rows: list[dict[str, np.ndarray]], seed: int, deterministic: bool, control_dt: float) -> pa.Table:
    if not rows:
        return STEPS.schema.empty_table()
    cat = {k: np.concatenate([r[k] for r in rows]) for k in rows[0] if k != "reward"}
    reward = np.concatenate([r["reward"] if r["reward"] is not None else np.full(r["step"].size, np.nan) for r in rows])
    order = np.lexsort((cat["step"], cat["episode"]))
    count = order.size

    def lists(values: np.ndarray) -> pa.Array:
        values = values[order]
        return pa.ListArray.from_arrays(np.arange(0, values.size + 1, values.shape[1], dtype=np.int32),
                                        pa.array(values.ravel(), pa.float64()))

    step = cat["step"][order]
    return check_table(STEPS, pa.table({
        "episode": pa.array(cat["episode"][order], pa.int64()),
        "eval_seed": pa.array(np.full(count, seed), pa.int64()),
        "deterministic": pa.array(np.full(count, deterministic), pa.bool_()),
        "step": pa.array(step, pa.int64()),
        "time_s": pa.array(step * control_dt, pa.float64()),
        "tip_x": pa.array(cat["tip"][order, 0]),
        "tip_y": pa.array(cat["tip"][order, 1]),
        "tip_z": pa.array(cat["tip"][order, 2]),
        "distance": pa.array(cat["distance"][order]),
        "reward": pa.array(reward[order], pa.float64(), mask=np.isnan(reward[order])),
        "action_magnitude": pa.array(cat["action_magnitude"][order].astype(np.float64)),
        "forces": lists(cat["forces"]),
        "nodes": lists(cat["nodes"]),
    }))


class CheckpointPolicy:
    """A trained controller (``softarm.rl.checkpoint.TrainedPolicy``) with per-row noise.

    The learners' actors are Tanh-Gaussians: force = f_max * tanh(u), u ~ N(mu(s), sigma),
    which is what ``TrainedPolicy.act`` samples with one torch generator for the batch. Here
    z comes from the episode streams instead and u = mu + sigma * z, the same distribution
    row by row; ``deterministic`` takes u = mu (``TrainedPolicy.act`` in deterministic mode).

    A matrix product's result for one row can depend (by ~1e-7) on how many rows it is
    computed with, which would make an episode depend on the batch size. So the actor always
    runs on one thread, on chunks of exactly ``CHUNK`` rows (zero-padded); each row's mean is
    then bit-identical for any batch (tests/test_evaluate.py checks it).
    """

    CHUNK = 64

    def __init__(self, loaded, deterministic: bool) -> None:
        import torch

        torch.set_num_threads(1)
        self.loaded = loaded
        self.noise = None if deterministic else "normal"

    def mean(self, state: np.ndarray) -> np.ndarray:
        """Pre-tanh mean u [B, 3n] (float64) of raw states [B, 6n+3]."""
        import torch

        batch = state.shape[0]
        padded = np.zeros((batch + (-batch) % self.CHUNK, state.shape[1]))
        padded[:batch] = state
        with torch.no_grad():
            chunks = [self.loaded.agent.mean(self.loaded.norm(chunk)).reshape(self.CHUNK, -1)
                      for chunk in np.split(padded, padded.shape[0] // self.CHUNK)]
        return torch.cat(chunks).double().numpy()[:batch]

    def act(self, state: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        u = self.mean(np.asarray(state, dtype=np.float64))
        if noise is not None:
            std = np.exp(self.loaded.agent.log_std.detach().double().numpy()).reshape(-1)
            u = u + std * noise
        return self.loaded.f_max * np.tanh(u)


def part_name(episode_start: int, episodes: int, eval_seed: int, deterministic: bool) -> str:
    """File name of one evaluation shard: its episode range, evaluation seed and action mode."""
    mode = "-mean" if deterministic else ""
    return f"part-{episode_start:06d}-{episode_start + episodes - 1:06d}-seed{eval_seed}{mode}.parquet"


def write_evaluation(root, result: EvalResult, cell: dict[str, object], episode_start: int, episodes: int,
                     eval_seed: int) -> dict[str, str]:
    """Write ``result`` into the lake at ``root`` under partition ``cell``; returns the paths by table.

    The steps file goes first: an episodes file in the lake implies its steps are there.
    """
    from softarm.lake.io import write_table

    deterministic = bool(result.episodes.column("deterministic")[0].as_py())
    name = part_name(episode_start, episodes, eval_seed, deterministic)
    paths = {}
    if result.steps.num_rows:
        paths["steps"] = str(write_table(root, STEPS, cell, name, result.steps))
    paths["episodes"] = str(write_table(root, EPISODES, cell, name, result.episodes))
    return paths


MLFLOW_DISABLE_ENV = "SOFTARM_NO_MLFLOW"
"""Set to 1 to turn MLflow logging of evaluations off (tests, quick runs)."""


def log_cell_summary(summary: dict[str, object], cell: dict[str, object], partition: str | Path,
                     parent: str | None, params: dict[str, object]) -> str | None:
    """Log the summary row of one evaluated cell to MLflow, nested under its training run.

    The run's key is the lake partition plus the noise seed and action mode, so logging the
    same evaluation again replaces its run.
    """
    from softarm.tracking import log_evaluation

    metrics = {k: float(v) for k, v in summary.items()
               if isinstance(v, (int, float)) and not isinstance(v, bool) and v is not None and k not in cell}
    label = " ".join(f"{k}={cell[k]}" for k in ("arch", "n", "seed", "scenario", "update"))
    key = f"{Path(partition).resolve()}|eval_seed={params.get('eval_seed')}|deterministic={summary.get('deterministic')}"
    return log_evaluation(
        run_name=f"eval {label}",
        params={**cell, **params},
        metrics=metrics,
        tags={"softarm.kind": "evaluation", "softarm.lake_partition": str(Path(partition).resolve())},
        parent=parent,
        key=key,
    )
