"""``softarm bench evaluate``: wall time of evaluations, projected to 10,000 episodes per cell.

Two controllers bracket the cost: the scripted one succeeds in about 100 control steps
(goal: 10,000 episodes under 2 minutes), the random one never succeeds, so every episode
runs the full 1000-step horizon (10 million control steps; goal: under 10 minutes). Each
measurement is a complete ``softarm evaluate`` minus start-up: episodes, metrics, the
per-step sample and the Parquet writes, on one core.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from softarm.bench import one_core
from softarm.config import SCENARIOS, EnvConfig
from softarm.evaluation.policies import PolicySpec, make_policy
from softarm.evaluation.runner import run_episodes
from softarm.lake.evaluation import write_evaluation

PROJECT_EPISODES = 10_000
GOALS_S = {"scripted": 120.0, "random": 600.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, default=4, help="sections per arm (default 4)")
    parser.add_argument("--scenario", default="nominal", help=f"{', '.join(SCENARIOS)} (default nominal)")
    parser.add_argument(
        "--fast-episodes",
        type=int,
        default=PROJECT_EPISODES,
        help=f"episodes of the scripted controller (default {PROJECT_EPISODES})",
    )
    parser.add_argument(
        "--slow-episodes", type=int, default=1000, help="episodes of the random controller (default 1000)"
    )
    parser.add_argument("--batch-size", type=int, default=1000, help="arms simulated at once (default 1000)")
    parser.add_argument("--step-episodes", type=int, default=20, help="episodes with per-step rows (default 20)")


def run(args: argparse.Namespace) -> dict:
    for name in ("fast_episodes", "slow_episodes", "batch_size"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1")
    config = EnvConfig()
    policies = {
        "scripted": (make_policy(PolicySpec(policy="scripted", n=args.n, env_config=config)), args.fast_episodes),
        "random": (make_policy(PolicySpec(policy="random", n=args.n, env_config=config)), args.slow_episodes),
    }
    rows = []
    with one_core() as core, tempfile.TemporaryDirectory() as lake:
        for name, (policy, episodes) in policies.items():
            start = time.perf_counter()
            result = run_episodes(
                policy,
                args.n,
                args.scenario,
                episodes,
                seed=0,
                config=config,
                step_episodes=args.step_episodes,
                batch_size=args.batch_size,
            )
            cell = {"arch": name, "n": args.n, "seed": 0, "scenario": args.scenario, "update": 0}
            write_evaluation(lake, result.episodes, result.steps, cell, 0, episodes, 0)
            wall = time.perf_counter() - start
            projected = wall * PROJECT_EPISODES / episodes
            success = result.episodes.column("success").to_numpy(zero_copy_only=False).mean()
            rows.append(
                {
                    "controller": name,
                    "episodes": episodes,
                    "success_rate": round(float(success), 3),
                    "control_steps": result.control_steps,
                    "wall_s": round(wall, 2),
                    "control_steps_per_s": round(result.control_steps / wall),
                    "projected_10k_s": round(projected, 1),
                    "goal_s": GOALS_S[name],
                    "meets_goal": projected < GOALS_S[name],
                }
            )
    return {"table": rows, "n": args.n, "scenario": args.scenario, "batch_size": args.batch_size, "core": core}
