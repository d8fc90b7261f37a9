"""``softarm train``: train centralised PPO or distributed MAPPO, resuming from DIR's checkpoints."""

from __future__ import annotations

import argparse

from softarm.budgets import DEFAULT_PRESET, PRESETS
from softarm.config import ARCHS, MAX_SECTIONS


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train PPO or MAPPO (resumes from the newest valid checkpoint in --out)",
        description="Train one (arch, n, seed) run. Rerunning the same command resumes it bit for bit.",
    )
    parser.add_argument(
        "--arch",
        required=True,
        help=f"the learner: {', '.join(ARCHS)} (PPO centralised, MAPPO and its ablations distributed)",
    )
    parser.add_argument("--n", required=True, type=int, help=f"sections / agents, 1..{MAX_SECTIONS}")
    parser.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    parser.add_argument(
        "--budget", default=DEFAULT_PRESET, help=f"budget preset: {', '.join(PRESETS)} (default: {DEFAULT_PRESET})"
    )
    parser.add_argument("--out", required=True, help="run folder: checkpoints/, metrics.parquet, train_summary.json")
    parser.add_argument("--config", default=None, help="config.yaml with env, train and budgets sections")
    parser.add_argument(
        "--checkpoint-minutes",
        type=float,
        default=10.0,
        help="also checkpoint (into DIR/resume) every M minutes of wall time, 0 = never "
        "(default 10); SIGTERM/SIGINT always checkpoint, then exit 143/130",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import math
    import sys

    from softarm.commands import writing
    from softarm.rl.train import TrainingInterrupted, resolve_spec, train

    if not (math.isfinite(args.checkpoint_minutes) and args.checkpoint_minutes >= 0):
        raise ValueError(f"--checkpoint-minutes must be a number >= 0, got {args.checkpoint_minutes}")
    spec = resolve_spec(args.arch, args.n, args.seed, args.budget, args.config)
    try:
        with writing(args.out):  # a full or read-only file system: one line naming the run folder
            summary = train(spec, args.out, progress=not args.no_progress, checkpoint_minutes=args.checkpoint_minutes)
    except TrainingInterrupted as stopped:
        print(f"softarm train: {stopped}", file=sys.stderr)
        return 128 + stopped.signum
    print(
        f"trained {summary['arch']} n={summary['n']} seed={summary['seed']}: {summary['updates']} updates, "
        f"{summary['env_steps']} env steps in {summary['wall_time_s']:.1f} s -> {args.out}"
    )
    return 0
