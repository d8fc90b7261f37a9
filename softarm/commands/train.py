"""``softarm train``: train centralised PPO or distributed MAPPO, resuming from DIR's checkpoints."""

from __future__ import annotations

import argparse

from softarm.config import MAX_SECTIONS


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train PPO or MAPPO (resumes from the newest valid checkpoint in --out)",
        description="Train one (arch, n, seed) run. Rerunning the same command resumes it bit for bit.",
    )
    parser.add_argument("--arch", required=True, help="ppo (centralised) or mappo (distributed)")
    parser.add_argument("--n", required=True, type=int, help=f"sections / agents, 1..{MAX_SECTIONS}")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--budget", default="default", help="smoke, default or paper (default: default)")
    parser.add_argument("--out", required=True, help="run folder: checkpoints/, metrics.parquet, train_summary.json")
    parser.add_argument("--config", default=None, help="config.yaml with env, train and budgets sections")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def _exit_on_sigterm(signum, frame) -> None:
    raise SystemExit(128 + signum)


def run(args: argparse.Namespace) -> int:
    import signal

    from softarm.rl.train import resolve_spec, train

    # SIGTERM (a cancelled workflow job) unwinds like Ctrl-C, so the MLflow run is marked KILLED.
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    spec = resolve_spec(args.arch, args.n, args.seed, args.budget, args.config)
    summary = train(spec, args.out, progress=not args.no_progress)
    print(f"trained {summary['arch']} n={summary['n']} seed={summary['seed']}: {summary['updates']} updates, "
          f"{summary['env_steps']} env steps in {summary['wall_time_s']:.1f} s -> {args.out}")
    return 0
