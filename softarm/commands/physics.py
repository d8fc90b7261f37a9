"""``softarm physics``: the convergence and stability study of docs/physics.md."""

from __future__ import annotations

import argparse
import json

from softarm.commands.bench import format_table
from softarm.configfile import env_config, load_config

GRID = (2, 3, 4, 6, 8, 12)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("physics", help="dt convergence and full-force stability study")
    parser.add_argument("--config", help="config.yaml whose env section to study (default: built-in)")
    parser.add_argument("--force-seed", type=int, default=0, help="seed of the random force sequence (default 0)")
    parser.add_argument(
        "--format", choices=("table", "json"), default="table", help="Markdown tables, or JSON (default table)"
    )
    parser.add_argument(
        "--spatial",
        action="store_true",
        help="also the spatial study: 12, 24 and 48 elements (tip compliance, first mode, trajectory; ~1 min)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from softarm.physics_study import convergence, full_force_stability, spatial_convergence

    config = env_config(load_config(args.config))
    result = {
        "convergence": [
            convergence(config, n, seed=args.force_seed, sequence=sequence)
            for sequence in ("random", "reaching")
            for n in GRID
        ],
        "stability": [full_force_stability(config, n) for n in GRID],
    }
    if args.spatial:
        result["spatial"] = spatial_convergence(config)
    if args.format == "json":
        print(json.dumps(result, indent=2))
    else:
        print(format_table(result["convergence"]))
        print()
        print(format_table(result["stability"]))
        if args.spatial:
            print()
            print(format_table(result["spatial"]))
    return 0
