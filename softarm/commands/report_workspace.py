"""``softarm report workspace``: the task family's analysis (:mod:`softarm.report.workspace`).

Registered by :func:`softarm.commands.report.register` beside the other analyses, with their
conventions: ``--out STEM`` and ``--figure PNG`` (here also ``--distance-figure PNG``), the grid
filters ``--archs``/``--n``/``--seeds``, ``--n-boot`` and ``--bootstrap-seed``. ``--config`` gives
the env section the family's theta and phi ranges and the rod's length come from (default: the
defaults of :class:`softarm.config.EnvConfig`).
"""

from __future__ import annotations

from pathlib import Path

from softarm.commands import bounded_int
from softarm.commands.report import _env_config, _filters, _print_paths, _restrict, _writes

MAX_BINS = 1000
"""Most bins ``--bins`` takes per axis: a map of 10^6 cells, far finer than any lake's episodes
(10^8 would exhaust memory before a line is written)."""


def register(sub) -> None:
    """Adds ``workspace`` to the subparsers ``sub`` of ``softarm report``."""
    workspace = sub.add_parser(
        "workspace", help="task family: summary per cell, success over (theta, phi) and vs distance from the rest tip"
    )
    _writes(workspace, "STEM.md, STEM.csv, STEM_map.csv, STEM_distance.csv", "PNG of success over (theta, phi) bins")
    workspace.add_argument(
        "--distance-figure", required=True, help="PNG of success vs the target's distance from the rest tip"
    )
    workspace.add_argument("--scenario", default="nominal", help="scenario of the two figures (default: %(default)s)")
    workspace.add_argument(
        "--bins",
        nargs=3,
        type=bounded_int(1, MAX_BINS),
        default=[6, 8, 6],
        metavar=("THETA", "PHI", "DISTANCE"),
        help=f"bins over theta, phi and the distance from the rest tip, each 1..{MAX_BINS} (default: %(default)s)",
    )
    workspace.add_argument(
        "--bootstrap-seed", type=int, default=0, help="seed of the bootstrap draws (default: %(default)s)"
    )
    _env_config(workspace, "the family's theta and phi ranges and the rod's length")
    _filters(workspace)
    workspace.set_defaults(func=_workspace)


def _workspace(args) -> int:
    from softarm.configfile import env_config, load_config
    from softarm.report.data import final_episodes
    from softarm.report.workspace import write_workspace

    env = env_config(load_config(args.config))
    if env.task.target_mode == "moving":  # the bins are of one target per episode; a moving one has many
        raise ValueError(
            f"--config {args.config}: env.task.target_mode is moving; the workspace analysis bins each "
            "episode's one target (sampled)"
        )
    episodes = _restrict(final_episodes(args.lake), args)
    paths = write_workspace(
        episodes,
        Path(args.out),
        Path(args.figure),
        Path(args.distance_figure),
        theta_range=env.task.target_theta,
        phi_range=env.task.target_phi,
        length=env.physics.length,
        scenario=args.scenario,
        n_boot=args.n_boot,
        bootstrap_seed=args.bootstrap_seed,
        bins=tuple(args.bins),
    )
    _print_paths(paths)
    return 0
