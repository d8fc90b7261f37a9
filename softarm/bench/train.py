"""``softarm bench train``: env steps/s and learner samples/s of PPO and MAPPO, and the paper-budget projection.

Each (arch, n) runs real updates of :class:`softarm.rl.train.Learner` (rollout of the budget's
arms, GAE, 5 epochs of the clipped update) on one core with torch threads = 1. The seconds per
update, interpolated linearly in n over the grid, times the paper budget's updates, summed
over all (arch, n) trainings and divided by the cores (one training per core), give
``projected_paper_hours``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

from softarm.bench import pinned_core
from softarm.configfile import load_config
from softarm.rl.hparams import ARCHS, resolve_budget

GRID_N = (2, 3, 4, 6, 8, 12)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, nargs="+", default=[2, 8, 12], help="sections to measure")
    parser.add_argument("--updates", type=int, default=4, help="timed updates per (arch, n), after one warm-up")
    parser.add_argument("--config", default=None, help="config.yaml (budgets.paper.train, train)")
    parser.add_argument("--cores", type=int, default=os.cpu_count() or 1, help="cores for the projection")


def measure(arch: str, n: int, updates: int, config: dict) -> dict:
    """Rates of ``updates`` paper-budget updates of (arch, n) after one warm-up update."""
    from softarm.rl.train import Learner, resolve_spec

    spec = resolve_spec(arch, n, 0, "paper")
    spec = dataclasses.replace(spec, budget=resolve_budget(config, "paper"))
    learner = Learner(spec)
    learner.step()
    start = time.perf_counter()
    metrics = [learner.step() for _ in range(updates)]
    seconds = (time.perf_counter() - start) / updates
    return {
        "arch": arch,
        "n": n,
        "num_arms": spec.budget.num_arms,
        "env_steps_per_s": round(float(np.median([m["env_steps_per_s"] for m in metrics]))),
        "samples_per_s": round(float(np.median([m["samples_per_s"] for m in metrics]))),
        "s_per_update": round(seconds, 4),
        "paper_hours_one_core": round(seconds * spec.budget.updates / 3600, 2),
    }


def run(args: argparse.Namespace) -> dict:
    import torch

    torch.set_num_threads(1)
    config = load_config(args.config)
    paper = resolve_budget(config, "paper")
    table = [measure(arch, n, args.updates, config) for arch in ARCHS for n in sorted(args.n)]
    projection = {}
    for arch in ARCHS:
        rows = [r for r in table if r["arch"] == arch]
        measured_n = [r["n"] for r in rows]
        seconds = [r["s_per_update"] for r in rows]
        for n in GRID_N:
            projection[f"{arch}-n{n}"] = float(np.interp(n, measured_n, seconds)) * paper.updates / 3600
    return {
        "table": table,
        "projected_paper_hours": round(sum(projection.values()) / args.cores, 2),
        "projected_hours_per_training": {k: round(v, 2) for k, v in projection.items()},
        "cores": args.cores,
        "core": pinned_core(),
        "paper_budget": dataclasses.asdict(paper),
    }
