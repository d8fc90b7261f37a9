"""The training loop of both architectures: rollout -> GAE -> clipped update -> log -> checkpoint.

:func:`train` is what ``softarm train`` runs. Everything that evolves from one update to the
next lives in a :class:`Learner`, whose :meth:`Learner.payload` is the checkpoint, so a run
resumed from update k continues exactly as if it had never stopped.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from softarm.budgets import PRESETS, TrainBudget, resolve_preset
from softarm.config import ARCHS, SEED_MAX, EnvConfig, to_dict
from softarm.configfile import env_config, load_config
from softarm.envs.core import ArmBatch, check_n_sections
from softarm.envs.observations import state_dim
from softarm.envs.task import TaskStream
from softarm.lake.schema import TRAINING
from softarm.rl.checkpoint import link_checkpoint, save_checkpoint
from softarm.rl.hparams import Hyperparams, arch_hparams, resolve_hparams
from softarm.rl.networks import build_agent
from softarm.rl.ppo import make_batch, make_optimizer, ppo_update
from softarm.rl.precision import Precision, announce, resolve_precision
from softarm.rl.records import git_commit, open_tracking, write_summary
from softarm.rl.resume import DETERMINISTIC_COLUMNS, resume
from softarm.rl.rollout import EpisodeStats, Rollout, RunningNorm, collect_rollout
from softarm.rl.rundir import RunDir
from softarm.rl.signals import StopSignals, TrainingInterrupted
from softarm.tracking import Tracker

METRIC_COLUMNS = tuple(TRAINING.schema.names)
"""The columns of a run's metrics, one row per update: the lake's training table."""


@dataclass(frozen=True)
class RunSpec:
    """One training run, fully resolved from the command line and ``config.yaml``."""

    arch: str
    n: int
    seed: int
    budget_name: str
    budget: TrainBudget
    hparams: Hyperparams
    env: EnvConfig

    def resolved(self) -> dict[str, Any]:
        """Plain nested dict of everything that determines the run (params, checkpoints)."""
        return {
            "arch": self.arch,
            "n": self.n,
            "seed": self.seed,
            "budget_name": self.budget_name,
            "budget": to_dict(self.budget),
            "train": to_dict(self.hparams),
            "env": to_dict(self.env),
        }

    def config_hash(self) -> str:
        """Hash of the configuration shared by a grid (budget, hyperparameters, env), not of arch/n/seed
        (a reward variant's hyperparameters are its own: ``ARCH_VARIANTS``)."""
        shared = {k: v for k, v in self.resolved().items() if k in ("budget", "train", "env")}
        return hashlib.sha256(json.dumps(shared, sort_keys=True).encode()).hexdigest()[:16]


def resolve_spec(arch: str, n: int, seed: int, budget: str, config_path: str | Path | None = None) -> RunSpec:
    """Validate the inputs (ValueError/FileNotFoundError, one line) before anything is written."""
    if arch not in ARCHS:
        raise ValueError(f"arch must be one of {', '.join(ARCHS)}; got {arch!r}")
    check_n_sections(n)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ValueError(f"seed must be an integer in 0..{SEED_MAX}, got {seed!r}")
    if budget not in PRESETS:
        raise ValueError(f"budget must be one of {', '.join(PRESETS)}; got {budget!r}")
    config = load_config(config_path)
    env = env_config(config)
    try:
        env.observation.check(n)
    except ValueError as err:
        raise ValueError(f"env.{err}") from None
    hparams = arch_hparams(arch, resolve_hparams(config))
    return RunSpec(arch, n, seed, budget, resolve_preset(config, budget).train, hparams, env)


class Learner:
    """Env, modules, optimiser, normaliser, RNGs and counters of one run (nominal scenario)."""

    def __init__(self, spec: RunSpec) -> None:
        torch.set_num_threads(1)
        torch.manual_seed(spec.seed)
        np.random.seed(spec.seed)
        self.spec = spec
        self.set_precision(resolve_precision(spec.hparams.precision))
        # The episodes' targets and starts, where the env draws them, come from the training's own
        # stream (its counter is in the env state, so in the checkpoint).
        self.env = ArmBatch(spec.n, spec.budget.num_arms, "nominal", spec.env, task_stream=TaskStream(spec.seed))
        self.agent = build_agent(spec.arch, spec.n, spec.hparams, observation=spec.env.observation)
        self.optimizer = make_optimizer(self.agent, spec.hparams)
        self.norm = RunningNorm(state_dim(spec.n), spec.hparams.normalize_obs)
        self.generator = torch.Generator().manual_seed(spec.seed)
        self.state = self.env.reset()
        if spec.hparams.stagger_arms:  # a stream of its own: the other draws stay as they are
            self.env.start_clocks(
                np.random.default_rng(spec.seed).integers(0, spec.env.task.horizon, spec.budget.num_arms)
            )
        self.episode = {"return": np.zeros(spec.budget.num_arms)}
        self.update = 0
        self.env_steps = 0
        self.history: dict[str, list[float]] = {k: [] for k in DETERMINISTIC_COLUMNS}

    def collect(self) -> tuple[Rollout, np.ndarray, EpisodeStats]:
        """One rollout from the current state (not advanced): (rollout, next state, finished episodes)."""
        return collect_rollout(
            self.env,
            self.agent,
            self.norm,
            self.generator,
            self.state,
            self.episode,
            self.spec.budget.steps_per_arm,
            reward=self.spec.hparams.reward,
        )

    def step(self) -> dict[str, float]:
        """One update: a rollout of every arm, GAE, the clipped update. Returns the update's metrics."""
        t0 = time.perf_counter()
        rollout, self.state, episodes = self.collect()
        t1 = time.perf_counter()
        batch = make_batch(self.agent, rollout, self.hparams)
        stats = ppo_update(self.agent, self.optimizer, batch, self.hparams, self.generator)
        t2 = time.perf_counter()
        samples = batch.obs.shape[0]
        self.update += 1
        self.env_steps += samples
        metrics = {**episodes._asdict(), **stats._asdict()}
        for key in DETERMINISTIC_COLUMNS:
            self.history[key].append(float(metrics[key]))
        return {key: float(metrics[key]) for key in DETERMINISTIC_COLUMNS} | {
            "env_steps_per_s": samples / (t1 - t0),
            "samples_per_s": samples / (t2 - t1),
        }

    def set_precision(self, precision: Precision) -> None:
        """Run the updates in ``precision.effective``: :attr:`hparams` is the spec's with it resolved."""
        self.precision = precision
        self.hparams = replace(self.spec.hparams, precision=precision.effective)

    def payload(self) -> dict[str, Any]:
        """The checkpoint: tensors and primitive containers only (``torch.load(weights_only=True)``)."""
        legacy = np.random.get_state()
        return {
            "arch": self.spec.arch,
            "n_sections": self.spec.n,
            "seed": self.spec.seed,
            "update": self.update,
            "env_steps": self.env_steps,
            "config": self.spec.resolved(),
            "precision": self.precision.effective,
            "model": self.agent.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "normalizer": self.norm.state_dict(),
            "rng": {
                "torch": self.generator.get_state(),
                "torch_global": torch.get_rng_state(),
                "numpy": [legacy[0], torch.from_numpy(legacy[1].astype(np.int64)), *legacy[2:]],
            },
            "env": {k: torch.from_numpy(v.copy(order="C")) for k, v in self.env.get_state().items()},
            "episode": {k: torch.from_numpy(v.copy()) for k, v in self.episode.items()},
            "history": {k: torch.tensor(v, dtype=torch.float64) for k, v in self.history.items()},
        }

    def load(self, payload: dict[str, Any]) -> None:
        # A run keeps its own precision: ``auto`` may resolve otherwise on the CPU it resumes on.
        # Checkpoints older than ``auto`` hold an explicit fp32 or bf16 in their config.
        began_in = payload.get("precision", payload["config"]["train"].get("precision", "fp32"))
        if began_in != self.precision.effective:
            resumed = Precision(self.spec.hparams.precision, began_in, f"resumed: the run began in {began_in}")
            self.set_precision(resumed)
        self.agent.load_state_dict(payload["model"])
        self.optimizer.load_state_dict(payload["optimizer"])
        self.norm.load_state_dict(payload["normalizer"])
        rng = payload["rng"]
        self.generator.set_state(rng["torch"])
        torch.set_rng_state(rng["torch_global"])
        np.random.set_state((rng["numpy"][0], rng["numpy"][1].numpy().astype(np.uint32), *rng["numpy"][2:]))
        self.env.set_state({k: v.numpy() for k, v in payload["env"].items()})
        self.state = self.env.state()
        self.episode = {k: v.numpy().copy() for k, v in payload["episode"].items()}
        self.history = {k: v.tolist() for k, v in payload["history"].items()}
        self.update = int(payload["update"])
        self.env_steps = int(payload["env_steps"])


def train(
    spec: RunSpec,
    out: str | Path,
    progress: bool = True,
    tracker: Tracker | None = None,
    checkpoint_minutes: float = 0.0,
) -> dict[str, Any]:
    """Train (or resume) the run ``spec`` into the run folder ``out`` (:class:`RunDir`); returns the
    summary written to train_summary.json.

    Checkpoints every ``budget.checkpoint_every`` updates and the last into ``checkpoints/``;
    besides, every ``checkpoint_minutes`` of wall time (0: never) and on SIGTERM/SIGINT into
    ``resume/`` only, so the scheduled files are the same however the run was interrupted.
    SIGTERM/SIGINT raise :class:`TrainingInterrupted` once the state is saved.
    ``tracker`` defaults to a :class:`softarm.tracking.Tracker` on the default store.
    The folder's lock (:meth:`RunDir.locked`) is held throughout: a second training into ``out``
    refuses in one line while this one runs.
    """
    from tqdm import tqdm

    run = RunDir(out)
    budget = spec.budget
    with run.locked():  # a second training into the folder refuses before anything is written
        with StopSignals() as stop:
            learner = Learner(spec)
            rows = resume(run, learner)  # the newest checkpoint of this configuration, if any
            announce(learner.precision)
            wall_base = rows[-1]["wall_time_s"] if rows and not math.isnan(rows[-1]["wall_time_s"]) else 0.0

            commit = git_commit()
            tracker = tracker or Tracker()
            tracker.stopping = lambda: stop.signum is not None  # a SIGTERM before a store call cuts it short too
            run_id = open_tracking(run, learner, tracker, commit)

            saved = learner.update  # the newest update on disk
            last_save = time.monotonic()

            def save(scheduled: bool) -> Path:
                nonlocal saved, last_save
                # Progress metrics first: a kill between the two leaves rows past the checkpoint, never fewer.
                run.write_progress(rows)
                newest = run.resume_checkpoint(learner.update)
                if scheduled:
                    save_checkpoint(run.checkpoint(learner.update), learner.payload())
                    link_checkpoint(run.checkpoint(learner.update), newest)
                else:
                    save_checkpoint(newest, learner.payload())
                run.prune_resume(keep=learner.update)
                saved, last_save = learner.update, time.monotonic()
                tracker.flush()
                return newest

            start = time.perf_counter()
            bar = tqdm(
                total=budget.updates, initial=learner.update, unit="upd", disable=not progress, dynamic_ncols=True
            )
            try:
                while learner.update < budget.updates and stop.signum is None:
                    metrics = learner.step()
                    row = {
                        "update": learner.update,
                        "env_steps": learner.env_steps,
                        "wall_time_s": wall_base + time.perf_counter() - start,
                    } | metrics
                    rows.append(row)
                    tracker.log_metrics({k: row[k] for k in METRIC_COLUMNS if k != "update"}, step=learner.update)
                    bar.update(1)
                    bar.set_postfix(
                        steps_s=f"{metrics['env_steps_per_s']:.0f}",
                        ret=f"{metrics['mean_return']:.2f}",
                        succ=f"{metrics['success_rate']:.2f}",
                        refresh=False,
                    )
                    scheduled = learner.update % budget.checkpoint_every == 0 or learner.update == budget.updates
                    due = checkpoint_minutes > 0 and time.monotonic() - last_save >= 60 * checkpoint_minutes
                    if scheduled or due:
                        save(scheduled)
                if learner.update < budget.updates:  # stopped by a signal
                    newest = save(scheduled=False) if learner.update > saved else None
                    raise TrainingInterrupted(stop.signum, learner.update, newest)
                # A rerun of a finished run whose outputs Snakemake removed: give the final state its names back.
                final, newest = run.checkpoint(budget.updates), run.resume_checkpoint(budget.updates)
                if not final.is_file():
                    link_checkpoint(newest, final)
                elif not newest.is_file():
                    link_checkpoint(final, newest)
                run.write_metrics(rows)
            except BaseException:
                tracker.finish(status="KILLED")
                raise
            finally:
                bar.close()
            tracker.finish()

        return write_summary(run, learner, rows, run_id, commit)
