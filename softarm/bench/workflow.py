"""``softarm bench workflow``: wall time of the whole paper-budget workflow on this machine, projected.

Every job of ``snakemake --config budget=paper`` gets a cost from a measurement made here:

- a training: the paper budget's updates x the seconds per update of ``softarm bench train``
  (new path and fp32 path, interpolated in n);
- an evaluation (final cell, curve checkpoint, baseline): its episodes x steps per episode x the
  measured seconds per arm-step of that controller at that n (``run_episodes`` on batches of
  1000 arms, metrics included), plus the measured start-up of a job. Learned episodes are
  charged ``--learned-episode-steps`` steps (default: the full horizon, an upper bound; a
  success ends an episode earlier), the random baseline the full horizon (it never succeeds),
  the scripted one its measured length;
- the small jobs (ingest, tables, figures): one start-up each.

The jobs are then list-scheduled on ``--cores`` cores (longest ready job first; an evaluation
becomes ready when its training ends), which gives ``projected_paper_hours``. With more than
one core, every job's compute is first multiplied by the slowdown measured when ``--cores``
identical trainings run at once (:func:`softarm.bench.train.side_by_side`, at the largest
measured n; a training by its arch's, an evaluation, which steps the same rod, by the mean of
the two): the workflow keeps that many jobs running, and the per-process rates above are
measured alone. ``projected_paper_hours_alone`` is the projection without it.
"""

from __future__ import annotations

import argparse
import dataclasses
import heapq
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from softarm.bench import pinned_core
from softarm.bench import train as bench_train
from softarm.budgets import resolve_preset
from softarm.config import PAPER_ARCHS, SCENARIOS, EnvConfig
from softarm.configfile import load_config
from softarm.rl.precision import PRECISIONS, cpu_capability, resolve_precision

AGGREGATE_JOBS = 16
"""Jobs after the evaluations that cost about a start-up each (tables, figures, MLflow, report)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--n", type=int, nargs="+", default=[2, 8, 12], help="sections to measure (others interpolated)"
    )
    parser.add_argument("--updates", type=int, default=3, help="timed training updates per (arch, n, path)")
    parser.add_argument(
        "--precision",
        default="auto",
        choices=PRECISIONS,
        help="the new path's train.precision (auto: bf16 where this CPU has native bf16, else fp32 alone)",
    )
    parser.add_argument(
        "--learned-episode-steps",
        type=int,
        default=None,
        help="control steps charged per learned episode (default: the horizon, an upper bound)",
    )
    parser.add_argument(
        "--config", default=None, help="the workflow's config file (budgets.paper); default: ./config.yaml if present"
    )
    parser.add_argument("--cores", type=int, default=os.cpu_count() or 1, help="cores the jobs share")


def startup_seconds() -> float:
    """Wall time of a fresh interpreter importing what an evaluation or training job imports."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import softarm.evaluation.runner, softarm.rl.train"], check=True)
    return time.perf_counter() - start


def seconds_per_arm_step(policy, n: int, env: EnvConfig, episodes: int = 1000, horizon: int = 40) -> float:
    """Seconds per control step of one arm when ``policy`` is evaluated 1000 arms at a time."""
    from softarm.evaluation.runner import run_episodes

    short = dataclasses.replace(env, task=dataclasses.replace(env.task, horizon=horizon))
    run_episodes(policy, n, "nominal", 16, seed=0, config=short, batch_size=16)  # warm-up (numba, allocations)
    start = time.perf_counter()
    result = run_episodes(policy, n, "nominal", episodes, seed=0, config=short, batch_size=1000)
    return (time.perf_counter() - start) / result.control_steps


def scripted_episode(n: int, env: EnvConfig) -> tuple[float, float]:
    """(seconds per arm-step, control steps per episode) of the scripted controller (deterministic)."""
    from softarm.evaluation.policies import PolicySpec, make_policy
    from softarm.evaluation.runner import run_episodes

    policy = make_policy(PolicySpec(policy="scripted", n=n, env_config=env))
    start = time.perf_counter()
    result = run_episodes(policy, n, "nominal", 1000, seed=0, config=env, batch_size=1000)
    return (time.perf_counter() - start) / result.control_steps, result.control_steps / 1000


def evaluation_costs(ns: list[int], env: EnvConfig) -> dict[str, dict[int, float]]:
    """Seconds per arm-step of each controller kind (learned arch or baseline) at each measured n."""
    from softarm.evaluation.policies import PolicySpec, make_policy
    from softarm.evaluation.trained import TrainedPolicy
    from softarm.rl.train import Learner, resolve_spec

    costs: dict[str, dict[int, float]] = {kind: {} for kind in (*PAPER_ARCHS, "random")}
    for n in ns:
        for arch in PAPER_ARCHS:
            # A freshly initialised actor costs what a trained one does per step.
            actor = TrainedPolicy(Learner(resolve_spec(arch, n, 0, "smoke")).payload())
            costs[arch][n] = seconds_per_arm_step(actor, n, env)
        costs["random"][n] = seconds_per_arm_step(make_policy(PolicySpec(policy="random", n=n, env_config=env)), n, env)
    return costs


@dataclasses.dataclass(frozen=True)
class Job:
    name: str
    seconds: float
    after: str | None = None
    """The job that must end first (an evaluation's training)."""


def schedule(jobs: list[Job], cores: int) -> float:
    """Makespan of list scheduling on ``cores``: whenever a core frees, it takes the longest ready job."""
    done_at: dict[str, float] = {}
    waiting = list(jobs)
    ready: list[tuple[float, str, float]] = []
    running: list[tuple[float, str]] = []
    clock = 0.0
    while waiting or ready or running:
        for job in [j for j in waiting if j.after is None or j.after in done_at]:
            waiting.remove(job)
            heapq.heappush(ready, (-job.seconds, job.name, job.seconds))
        while ready and len(running) < cores:
            _, name, seconds = heapq.heappop(ready)
            heapq.heappush(running, (clock + seconds, name))
        if not running:
            raise ValueError("a job waits for one that does not exist")
        clock, name = heapq.heappop(running)
        done_at[name] = clock
    return clock


def interp(values: dict[int, float], n: int) -> float:
    ns = sorted(values)
    return float(np.interp(n, ns, [values[k] for k in ns]))


def workflow_jobs(
    train_s: dict[tuple[str, int], float],
    eval_s: dict[str, dict[int, float]],
    scripted: dict[int, tuple[float, float]],
    startup: float,
    config: dict,
    learned_steps: int,
    slowdown: dict[str, float] | None = None,
) -> list[Job]:
    """Every job of the paper-budget workflow (grid: both archs, all n, seed 0, three scenarios,
    both baselines). ``slowdown`` (arch -> factor, default 1) scales each training's compute; the
    evaluations' compute is scaled by the mean factor; start-ups are not scaled."""
    slowdown = slowdown or dict.fromkeys(PAPER_ARCHS, 1.0)
    eval_factor = float(np.mean([slowdown[arch] for arch in PAPER_ARCHS]))
    paper = resolve_preset(config, "paper")
    budget, episodes = paper.train, paper.evaluate.episodes
    baseline_episodes, curve_episodes = paper.evaluate.baseline_episodes, paper.evaluate.curve_episodes
    horizon = EnvConfig().task.horizon
    checkpoints = -(-budget.updates // paper.evaluate.curve_every)  # the checkpoints the curves evaluate
    jobs = []
    for arch in PAPER_ARCHS:
        for n in bench_train.GRID_N:
            run = f"train/{arch}/n{n}"
            per_step = eval_factor * interp(eval_s[arch], n)
            jobs.append(Job(run, startup + slowdown[arch] * train_s[arch, n] * budget.updates))
            jobs.append(Job(f"ingest/{arch}/n{n}", startup, after=run))
            jobs.append(
                Job(f"curve/{arch}/n{n}", startup + checkpoints * curve_episodes * learned_steps * per_step, after=run)
            )
            jobs += [
                Job(f"evaluate/{arch}/n{n}/{sc}", startup + episodes * learned_steps * per_step, after=run)
                for sc in SCENARIOS
            ]
    for n in bench_train.GRID_N:
        random_s = eval_factor * interp(eval_s["random"], n) * horizon
        scripted_s = eval_factor * interp({k: v[0] * v[1] for k, v in scripted.items()}, n)
        for sc in SCENARIOS:
            jobs.append(Job(f"baseline/random/n{n}/{sc}", startup + baseline_episodes * random_s))
            jobs.append(Job(f"baseline/scripted/n{n}/{sc}", startup + baseline_episodes * scripted_s))
    jobs += [Job(f"aggregate/{i}", startup) for i in range(AGGREGATE_JOBS)]
    return jobs


def run(args: argparse.Namespace) -> dict:
    import torch

    torch.set_num_threads(1)
    config = load_config(args.config or ("config.yaml" if Path("config.yaml").is_file() else None))
    env = EnvConfig()
    learned_steps = args.learned_episode_steps or env.task.horizon
    if learned_steps < 1:
        raise ValueError(f"--learned-episode-steps must be >= 1, got {learned_steps}")
    ns = sorted(args.n)
    precision = resolve_precision(args.precision).effective
    table = [bench_train.measure(arch, n, args.updates, config, precision) for arch in PAPER_ARCHS for n in ns]
    eval_s = evaluation_costs(ns, env)
    scripted = {n: scripted_episode(n, env) for n in ns}
    startup = startup_seconds()
    contention = [
        bench_train.side_by_side(arch, ns[-1], args.updates, config, precision, args.cores)
        for arch in (PAPER_ARCHS if args.cores > 1 else ())
    ]
    slowdown = {row["arch"]: row["slowdown"] for row in contention} or None
    hours = {}
    for path in dict.fromkeys((bench_train.OLD_PATH, precision)):
        train_s = bench_train.per_update_seconds(table, f"s_per_update_{path}")
        jobs = workflow_jobs(train_s, eval_s, scripted, startup, config, learned_steps, slowdown)
        hours[path] = schedule(jobs, args.cores) / 3600
        if path == precision:
            alone = schedule(workflow_jobs(train_s, eval_s, scripted, startup, config, learned_steps), args.cores)
            core_hours = {
                kind: sum(j.seconds for j in jobs if j.name.startswith(kind)) / 3600
                for kind in ("train", "evaluate", "curve", "baseline", "ingest", "aggregate")
            }
    rows = [{"jobs": kind, "core_hours": round(h, 2)} for kind, h in core_hours.items()]
    return {
        "table": rows,
        "precision": precision,
        "precision_requested": args.precision,
        "cpu_capability": cpu_capability(),
        "projected_paper_hours": round(hours[precision], 2),
        "projected_paper_hours_alone": round(alone / 3600, 2),
        "side_by_side": contention,
        "projected_paper_hours_fp32": round(hours[bench_train.OLD_PATH], 2),
        "speedup_vs_fp32": round(hours[bench_train.OLD_PATH] / hours[precision], 2),
        "learned_episode_steps": learned_steps,
        "eval_us_per_arm_step": {k: {n: round(v * 1e6, 2) for n, v in per_n.items()} for k, per_n in eval_s.items()},
        "scripted_episode_steps": {n: v[1] for n, v in scripted.items()},
        "startup_s": round(startup, 2),
        "training": table,
        "cores": args.cores,
        "core": pinned_core(),
    }
