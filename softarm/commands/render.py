"""``softarm render``: an animated GIF of one episode of a checkpoint or a baseline."""

from __future__ import annotations

import argparse
from pathlib import Path

from softarm.atomic import atomic_write
from softarm.config import BASELINES, SCENARIOS


def register(subparsers) -> None:
    parser = subparsers.add_parser("render", help="animate one episode (GIF)")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--checkpoint", type=Path, help="trained policy file")
    source.add_argument("--policy", choices=BASELINES, help="a baseline instead of a checkpoint")
    parser.add_argument("--n", type=int, help="sections (required with --policy)")
    parser.add_argument("--scenario", default="nominal", help=f"{', '.join(SCENARIOS)} (default nominal)")
    parser.add_argument("--episode", type=int, default=0, help="episode index (its noise stream; default 0)")
    parser.add_argument(
        "--eval-seed", type=int, default=0, help="evaluation seed: the action noise streams (default 0)"
    )
    parser.add_argument("--deterministic", action="store_true", help="mean action instead of sampling")
    parser.add_argument("--config", type=Path, help="config.yaml whose env section is used")
    parser.add_argument("--frames", type=int, default=50, help="frames in the GIF at most (default 50)")
    parser.add_argument("--fps", type=int, default=10, help="frames per second (default 10)")
    parser.add_argument("--out", type=Path, required=True, help="GIF path")
    parser.set_defaults(func=run)


def _policy(args: argparse.Namespace):
    from softarm.configfile import env_config, load_config
    from softarm.evaluation.policies import PolicySpec, make_policy

    return make_policy(
        PolicySpec(
            checkpoint=args.checkpoint,
            policy=args.policy,
            n=args.n,
            deterministic=args.deterministic,
            env_config=env_config(load_config(args.config)) if args.config else None,
        )
    )


def run(args: argparse.Namespace) -> int:
    import imageio.v2 as imageio
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from softarm.evaluation.runner import run_episodes

    if args.frames < 2 or args.fps < 1:
        raise ValueError("--frames must be >= 2 and --fps >= 1")
    if args.episode < 0:
        raise ValueError(f"--episode must be >= 0, got {args.episode}")
    policy = _policy(args)
    n, cfg = policy.n_sections, policy.env_config
    label = f"{policy.arch} update {policy.update}" if args.checkpoint is not None else policy.arch
    result = run_episodes(
        policy,
        n,
        args.scenario,
        1,
        args.eval_seed,
        episode_start=args.episode,
        config=cfg,
        step_episodes=args.episode + 1,
    )
    steps = result.steps.to_pydict()
    nodes = np.asarray(steps["nodes"]).reshape(len(steps["step"]), -1, 3)
    tip = nodes[:, -1]
    # The target at each step: the episode's own (sampled or moving), recorded with the steps.
    target = np.stack([steps["target_x"], steps["target_y"], steps["target_z"]], axis=1)
    episode = result.episodes.to_pylist()[0]
    picks = np.unique(np.linspace(0, len(nodes) - 1, args.frames).round().astype(int))
    reach = cfg.physics.length * 1.05
    frames = []
    fig = plt.figure(figsize=(4.5, 4.5))
    for i in picks:
        fig.clf()
        ax = fig.add_subplot(projection="3d")
        ax.plot(*nodes[i].T, "o-", color="tab:blue", lw=3, ms=3)
        ax.plot(*tip[: i + 1].T, "k--", lw=1)
        ax.scatter(*target[i], marker="*", s=150, color="red")
        ax.set(xlim=(-0.1, reach), ylim=(-reach / 2, reach / 2), zlim=(-reach / 2, reach / 2))
        ax.set_title(
            f"{label}, n={n}, {args.scenario}\nt = {steps['time_s'][i]:.3f} s, d = {steps['distance'][i]:.3f} m",
            fontsize=9,
        )
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    atomic_write(
        args.out, lambda handle: imageio.mimsave(handle, frames, format="GIF", duration=1.0 / args.fps, loop=0)
    )
    print(
        f"{args.out}: {len(frames)} frames, success={episode['success']}, "
        f"final distance {episode['final_distance']:.4f} m, {episode['episode_length']} steps"
    )
    return 0
