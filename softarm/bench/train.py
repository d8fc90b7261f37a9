"""``softarm bench train``: the learner's old path (fp32) against the new one, and the paper-budget projection.

Each (arch, n) runs real updates of :class:`softarm.rl.train.Learner` (rollout of the budget's
arms, GAE, 5 epochs of the clipped update) on one core with torch threads = 1, once with
``precision=fp32`` (the old path) and once with the new path's precision (``--precision``,
default bf16), their updates interleaved so a load change on a shared machine hits both
alike. ``speedup`` is the ratio of learner samples/s (the update, not the rollout, which runs
in fp32 in both). The new path's seconds per update, interpolated linearly in n over the
grid, times the paper budget's updates, summed over all (arch, n) trainings and divided by
the cores, give ``projected_paper_hours`` (training only; ``softarm bench workflow`` adds the
evaluations and schedules the jobs).
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from softarm.bench import MACHINE_CORES, pinned_core
from softarm.budgets import resolve_preset
from softarm.config import PAPER_ARCHS
from softarm.configfile import load_config
from softarm.rl.precision import PRECISIONS, cpu_capability, resolve_precision

GRID_N = (2, 3, 4, 6, 8, 12)
OLD_PATH = "fp32"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, nargs="+", default=[2, 8, 12], help="sections to measure")
    parser.add_argument("--updates", type=int, default=4, help="timed updates per (arch, n, path), after one warm-up")
    parser.add_argument(
        "--precision",
        default="auto",
        choices=PRECISIONS,
        help="the new path's train.precision (auto: bf16 where this CPU has native bf16, else fp32 alone)",
    )
    parser.add_argument("--config", default=None, help="config.yaml (budgets.paper.train, train)")
    parser.add_argument("--cores", type=int, default=os.cpu_count() or 1, help="cores for the projection")


def _paper_learner(arch: str, n: int, config: dict, precision: str):
    """A :class:`softarm.rl.train.Learner` of the paper budget (with the config's overrides) at ``precision``."""
    from softarm.rl.train import Learner, resolve_spec

    spec = resolve_spec(arch, n, 0, "paper")
    spec = dataclasses.replace(spec, budget=resolve_preset(config, "paper").train)
    return Learner(dataclasses.replace(spec, hparams=dataclasses.replace(spec.hparams, precision=precision)))


def measure(arch: str, n: int, updates: int, config: dict, precision: str) -> dict:
    """Median rates of ``updates`` paper-budget updates of (arch, n) on each path, after one warm-up each."""
    if updates < 1:
        raise ValueError(f"--updates must be >= 1, got {updates}")
    learners = {p: _paper_learner(arch, n, config, p) for p in dict.fromkeys((OLD_PATH, precision))}
    for learner in learners.values():
        learner.step()
    metrics: dict[str, list[dict]] = {p: [] for p in learners}
    seconds: dict[str, list[float]] = {p: [] for p in learners}
    for _ in range(updates):
        for p, learner in learners.items():
            start = time.perf_counter()
            metrics[p].append(learner.step())
            seconds[p].append(time.perf_counter() - start)
    median = {
        p: {k: float(np.median([m[k] for m in ms])) for k in ("env_steps_per_s", "samples_per_s")}
        for p, ms in metrics.items()
    }
    new = median[precision]
    s_new = float(np.median(seconds[precision]))
    return {
        "arch": arch,
        "n": n,
        "env_steps_per_s": round(new["env_steps_per_s"]),
        "samples_per_s_fp32": round(median[OLD_PATH]["samples_per_s"]),
        f"samples_per_s_{precision}": round(new["samples_per_s"]),
        "speedup": round(new["samples_per_s"] / median[OLD_PATH]["samples_per_s"], 2),
        "s_per_update_fp32": round(float(np.median(seconds[OLD_PATH])), 4),
        f"s_per_update_{precision}": round(s_new, 4),
        "paper_hours_one_core": round(s_new * learners[precision].spec.budget.updates / 3600, 2),
    }


def _timed_updates(arch: str, n: int, updates: int, config: dict, precision: str, core: int, barrier) -> list[float]:
    """One training pinned to ``core``: seconds of each of ``updates`` updates, timed once every
    process of the round has done its warm-up update (``barrier``)."""
    import torch

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {core})
    torch.set_num_threads(1)
    learner = _paper_learner(arch, n, config, precision)
    learner.step()
    barrier.wait()
    seconds = []
    for _ in range(updates):
        start = time.perf_counter()
        learner.step()
        seconds.append(time.perf_counter() - start)
    return seconds


def side_by_side(arch: str, n: int, updates: int, config: dict, precision: str, cores: int) -> dict:
    """Median seconds per paper-budget update of (arch, n) alone, then with ``cores`` identical
    trainings at once (one process per core, pinned), and their ratio ``slowdown``: the workflow
    runs ``--cores`` jobs at a time, and they share caches, memory bandwidth and, on a virtual
    machine, whatever the host shares under the vCPUs."""
    if updates < 1:
        raise ValueError(f"--updates must be >= 1, got {updates}")
    if not 1 <= cores <= len(MACHINE_CORES):
        raise ValueError(f"--cores must be in 1..{len(MACHINE_CORES)} (the usable cores), got {cores}")
    context = multiprocessing.get_context("spawn")

    def median_seconds(processes: int) -> float:
        with context.Manager() as manager, ProcessPoolExecutor(processes, mp_context=context) as pool:
            barrier = manager.Barrier(processes, timeout=900)  # a worker that fails breaks it, not hangs it
            runs = [
                pool.submit(_timed_updates, arch, n, updates, config, precision, core, barrier)
                for core in MACHINE_CORES[:processes]
            ]
            return float(np.median([s for run in runs for s in run.result()]))

    alone, together = median_seconds(1), median_seconds(cores)
    return {
        "arch": arch,
        "n": n,
        "processes": cores,
        "s_per_update_alone": round(alone, 4),
        "s_per_update_side_by_side": round(together, 4),
        "slowdown": round(together / alone, 3),
    }


def per_update_seconds(table: list[dict], key: str) -> dict[tuple[str, int], float]:
    """Seconds per update of every (arch, n) of the grid, interpolated linearly in n (flat beyond the ends)."""
    out = {}
    for arch in PAPER_ARCHS:
        rows = sorted((r for r in table if r["arch"] == arch), key=lambda r: r["n"])
        for n in GRID_N:
            out[arch, n] = float(np.interp(n, [r["n"] for r in rows], [r[key] for r in rows]))
    return out


def run(args: argparse.Namespace) -> dict:
    import torch

    torch.set_num_threads(1)
    config = load_config(args.config)
    precision = resolve_precision(args.precision).effective
    paper = resolve_preset(config, "paper").train
    table = [measure(arch, n, args.updates, config, precision) for arch in PAPER_ARCHS for n in sorted(args.n)]
    hours = {
        path: {
            f"{a}-n{n}": s * paper.updates / 3600
            for (a, n), s in per_update_seconds(table, f"s_per_update_{path}").items()
        }
        for path in dict.fromkeys((OLD_PATH, precision))
    }
    projection = hours[precision]
    return {
        "table": table,
        "precision": precision,
        "precision_requested": args.precision,
        "cpu_capability": cpu_capability(),
        "projected_paper_hours": round(sum(projection.values()) / args.cores, 2),
        "projected_paper_hours_fp32": round(sum(hours[OLD_PATH].values()) / args.cores, 2),
        "speedup_vs_fp32": round(sum(hours[OLD_PATH].values()) / sum(projection.values()), 2),
        "projected_hours_per_training": {k: round(v, 2) for k, v in projection.items()},
        "cores": args.cores,
        "core": pinned_core(),
        "paper_budget": dataclasses.asdict(paper),
    }
