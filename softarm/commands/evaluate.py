"""``softarm evaluate`` and ``softarm evaluate-curve``: evaluations into the results lake."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from softarm.config import BASELINES, SCENARIOS
from softarm.layout import WorkflowDir
from softarm.rl.rundir import RunDir


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate a checkpoint or a baseline over many episodes into the lake",
        description="Run E episodes of a controller in one scenario and write one row per episode to "
        "LAKE/episodes/ (and per-step rows of the first --step-episodes episodes to LAKE/steps/).",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", type=Path, help="trained policy file (softarm.rl.checkpoint)")
    src.add_argument("--policy", choices=BASELINES, help="a baseline instead of a checkpoint")
    p.add_argument("--n", type=int, help="sections (required with --policy; with --checkpoint, the expected n)")
    _common(p)
    p.add_argument("--episode-start", type=int, default=0, help="first episode index A (default 0)")
    p.add_argument("--update", type=int, help="update label for a baseline (default 0)")
    p.add_argument(
        "--mean-action-out",
        type=Path,
        help="also evaluate the checkpoint's mean action into this lake (no step rows): over the same "
        "episodes where the task is drawn, else its one episode 0 (with the scenario's fixed start, "
        "target, impulse and failure, every such episode is the same)",
    )
    p.set_defaults(func=run_evaluate)

    c = subparsers.add_parser(
        "evaluate-curve",
        help="evaluate every checkpoint of a training run (learning curves)",
        description="Evaluate RUN/checkpoints/update_*.pt in one process; rows go to LAKE/episodes/ "
        "in each checkpoint's update= partition.",
    )
    c.add_argument("--run", type=Path, required=True, help="training run directory")
    c.add_argument("--n", type=int, help="expected sections")
    c.add_argument(
        "--every",
        type=int,
        help="evaluate the checkpoints of updates that are multiples of K, and the last one "
        "(default: the budget's curve_every)",
    )
    _common(c, curve=True)
    c.set_defaults(func=run_curve)


def _common(p: argparse.ArgumentParser, curve: bool = False) -> None:
    p.add_argument("--scenario", required=True, help=", ".join(SCENARIOS))
    p.add_argument(
        "--episodes",
        type=int,
        help="episodes E (default: the budget's "
        f"{'curve_episodes' if curve else 'episodes'}, softarm.budgets with the config's overrides)",
    )
    p.add_argument(
        "--eval-seed", type=int, required=True, help="evaluation seed: the action noise streams (the lake's eval_seed)"
    )
    p.add_argument("--out", type=Path, default=WorkflowDir().lake, help="lake root (default: %(default)s)")
    p.add_argument("--config", type=Path, help="config.yaml (env overrides and budgets)")
    p.add_argument("--budget", help="budget preset for the defaults (default: the config's 'budget', else default)")
    p.add_argument("--deterministic", action="store_true", help="use the mean action instead of sampling")
    p.add_argument(
        "--step-episodes",
        type=int,
        help=f"record per-step rows of episodes 0..K-1 (default: {'0' if curve else 'the budget step_episodes'})",
    )
    p.add_argument("--batch-size", type=int, default=1000, help="arms simulated at once (default 1000)")
    p.add_argument(
        "--arch", help="the arch the checkpoint must be, which the lake records (with --policy: the policy's name)"
    )
    p.add_argument(
        "--seed-label",
        type=int,
        help="training-seed partition label (default: the checkpoint's training seed; --eval-seed for a baseline)",
    )
    p.add_argument("--no-mlflow", action="store_true", help="do not log to MLflow (or set SOFTARM_NO_MLFLOW=1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _budget_default(args: argparse.Namespace, cfg: dict, key: str) -> int:
    """``key`` of the evaluation budget of preset --budget, else the config's ``budget``, else the
    default preset, with the config's overrides (:mod:`softarm.budgets`)."""
    from softarm.budgets import DEFAULT_PRESET, PRESETS, resolve_preset

    if args.budget is not None and args.budget not in PRESETS:
        raise ValueError(f"--budget must be one of {', '.join(PRESETS)}; got {args.budget!r}")
    return getattr(resolve_preset(cfg, args.budget or cfg.get("budget") or DEFAULT_PRESET).evaluate, key)


def _positive(name: str, value: int, low: int, high: int | None = None) -> None:
    if value < low:
        raise ValueError(f"{name} must be >= {low}, got {value}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}, got {value}")


def _check_arguments(args: argparse.Namespace, curve: bool) -> None:
    """The plain checks of the arguments, each error naming its flag, before anything is read:
    every value that becomes a lake partition or column within what the lake holds."""
    from softarm.config import MAX_SECTIONS, SEED_MAX
    from softarm.lake.schema import INT64_MAX

    if args.scenario not in SCENARIOS:
        raise ValueError(f"--scenario must be one of {', '.join(SCENARIOS)}; got {args.scenario!r}")
    _positive("--eval-seed", args.eval_seed, 0, SEED_MAX)
    if args.n is not None and not 1 <= args.n <= MAX_SECTIONS:
        raise ValueError(f"--n must be in 1..{MAX_SECTIONS}, got {args.n}")
    flags = [("--seed-label", args.seed_label, SEED_MAX)]
    if not curve:
        flags += [("--episode-start", args.episode_start, INT64_MAX), ("--update", args.update, INT64_MAX)]
    for flag, value, high in flags:
        if value is not None:
            _positive(flag, value, 0, high)


def _settings(args: argparse.Namespace, curve: bool) -> tuple[dict, int, int]:
    from softarm.configfile import load_config
    from softarm.lake.schema import INT64_MAX

    _check_arguments(args, curve)
    cfg = load_config(args.config)
    episodes = (
        args.episodes
        if args.episodes is not None
        else _budget_default(args, cfg, "curve_episodes" if curve else "episodes")
    )
    steps = args.step_episodes
    if steps is None:
        steps = 0 if curve else _budget_default(args, cfg, "step_episodes")
    # The episode column holds episode_start .. episode_start + episodes - 1.
    _positive("--episodes", episodes, 1, INT64_MAX - (0 if curve else args.episode_start) + 1)
    _positive("--step-episodes", steps, 0)
    _positive("--batch-size", args.batch_size, 1)
    return cfg, episodes, steps


def _policy(
    args: argparse.Namespace, cfg: dict, checkpoint: Path | None, baseline: str | None, deterministic: bool = False
):
    """The controller of ``checkpoint`` or ``baseline``, checked against the flags and acting in
    --config's env; it takes the mean action with --deterministic or ``deterministic``."""
    from softarm.configfile import env_config
    from softarm.evaluation.policies import PolicySpec, make_policy

    return make_policy(
        PolicySpec(
            checkpoint=checkpoint,
            policy=baseline,
            n=args.n,
            arch=args.arch,
            deterministic=args.deterministic or deterministic,
            env_config=env_config(cfg) if args.config else None,
        )
    )


def _evaluate_one(
    args,
    policy,
    cell: dict,
    episodes: int,
    episode_start: int,
    step_episodes: int,
    parent: str | None,
    source: str,
    out: Path | None = None,
) -> dict:
    """Evaluates ``policy`` in ``cell`` into the lake ``out`` (default --out), prints its summary
    and logs it to MLflow unless told not to."""
    import polars as pl
    from tqdm import tqdm

    from softarm.commands import writing
    from softarm.evaluation.runner import run_episodes
    from softarm.lake.evaluation import write_evaluation
    from softarm.lake.query import format_frame
    from softarm.lake.schema import EPISODES
    from softarm.lake.summary import summarize
    from softarm.tracking import MLFLOW_DISABLE_ENV, log_cell_summary

    EPISODES.partition_dir(**cell)  # a value the lake cannot hold (a crafted checkpoint's) stops it here
    label = f"{cell['arch']} n={cell['n']} seed={cell['seed']} {cell['scenario']} update={cell['update']}"
    with tqdm(total=episodes, desc=label, unit="ep", disable=True if args.quiet else None, file=sys.stderr) as bar:
        result = run_episodes(
            policy,
            int(cell["n"]),
            cell["scenario"],
            episodes,
            args.eval_seed,
            episode_start=episode_start,
            config=policy.env_config,
            step_episodes=step_episodes,
            batch_size=args.batch_size,
            progress=bar.update,
        )
    with writing(out or args.out):  # a full or read-only file system: one line naming the lake
        paths = write_evaluation(
            out or args.out, result.episodes, result.steps, cell, episode_start, episodes, args.eval_seed
        )
    summary = summarize(pl.from_arrow(result.episodes).with_columns(**{k: pl.lit(v) for k, v in cell.items()}))
    print(format_frame(summary))
    for table, path in paths.items():
        print(f"{table}: {path}")
    if not (args.no_mlflow or os.environ.get(MLFLOW_DISABLE_ENV) == "1"):
        log_cell_summary(
            summary.row(0, named=True),
            cell,
            Path(paths["episodes"]).parent,
            parent,
            params={
                "episodes": episodes,
                "episode_start": episode_start,
                "eval_seed": args.eval_seed,
                "deterministic": policy.noise is None,
                "source": source,
                "batch_size": args.batch_size,
            },
        )
    return paths


def run_evaluate(args: argparse.Namespace) -> int:
    cfg, episodes, step_episodes = _settings(args, curve=False)
    if args.checkpoint is not None:
        if args.update is not None:
            raise ValueError("--update labels baselines only; a checkpoint has its own update")
        if args.mean_action_out is not None and args.mean_action_out.resolve() == args.out.resolve():
            raise ValueError("--mean-action-out must be a lake other than --out (episode 0 would be written twice)")
        loaded = _policy(args, cfg, args.checkpoint, None)
        seed_label = args.seed_label if args.seed_label is not None else loaded.seed
        cell = {"arch": loaded.arch, "n": loaded.n_sections, "update": int(loaded.update)}
        parent, source = RunDir.of_checkpoint(args.checkpoint.resolve()).mlflow_run_id(), str(args.checkpoint.resolve())
    elif args.mean_action_out is not None:
        raise ValueError("--mean-action-out needs --checkpoint: a baseline has no mean action")
    else:
        loaded = _policy(args, cfg, None, args.policy)
        seed_label = args.seed_label
        cell = {"arch": loaded.arch, "n": loaded.n_sections, "update": args.update or 0}
        parent, source = None, args.policy
    cell = {
        "arch": cell["arch"],
        "n": cell["n"],
        "seed": args.eval_seed if seed_label is None else seed_label,
        "scenario": args.scenario,
        "update": cell["update"],
    }
    _evaluate_one(args, loaded, cell, episodes, args.episode_start, step_episodes, parent, source)
    if args.mean_action_out is not None:
        from softarm.envs.task import needs_draws

        mean = _policy(args, cfg, args.checkpoint, None, deterministic=True)
        # A drawn task: the same episodes (the same draws, by eval seed and index) by the mean action.
        # The paper's fixed task makes every mean-action episode the same: one says it all.
        drawn = needs_draws(mean.env_config, args.scenario)
        count, start = (episodes, args.episode_start) if drawn else (1, 0)
        _evaluate_one(args, mean, cell, count, start, 0, parent, source, out=args.mean_action_out)
    return 0


def run_curve(args: argparse.Namespace) -> int:
    cfg, episodes, step_episodes = _settings(args, curve=True)
    if not args.run.is_dir():
        raise FileNotFoundError(f"run directory {args.run} does not exist")
    every = args.every if args.every is not None else _budget_default(args, cfg, "curve_every")
    _positive("--every", every, 1)
    run = RunDir(args.run)
    files = run.checkpoints()
    if not files:
        raise FileNotFoundError(f"no checkpoints {run.checkpoint_dir}/update_*.pt")
    files = [(update, path) for update, path in files if update % every == 0 or update == files[-1][0]]
    # Load and check every checkpoint before the first evaluation writes anything.
    loaded = [_policy(args, cfg, path, None) for _, path in files]
    archs = {(p.arch, p.n_sections) for p in loaded}
    if len(archs) > 1:
        raise ValueError(f"checkpoints of {args.run} disagree on (arch, n): {sorted(archs)}")
    parent = run.mlflow_run_id()
    seed_label = args.seed_label if args.seed_label is not None else loaded[0].seed
    for (_, path), policy in zip(files, loaded):
        cell = {
            "arch": policy.arch,
            "n": policy.n_sections,
            "seed": args.eval_seed if seed_label is None else seed_label,
            "scenario": args.scenario,
            "update": int(policy.update),
        }
        _evaluate_one(args, policy, cell, episodes, 0, step_episodes, parent, str(path.resolve()))
    return 0
