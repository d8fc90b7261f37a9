"""``softarm report observability``: the local-observability study over several labelled lakes
(:mod:`softarm.report.observability`, written by :mod:`softarm.report.observability_render`), one
``--setting LABEL=LAKE`` per workflow directory."""

from __future__ import annotations

import argparse
from pathlib import Path

from softarm.commands import add_n_boot, labelled_lake


def register(sub) -> None:
    """Adds ``observability`` to the subparsers ``sub`` of ``softarm report``."""
    parser = sub.add_parser(
        "observability",
        help="local observation and message topologies: the family of comparisons over settings' lakes",
    )
    parser.add_argument(
        "--setting",
        action="append",
        required=True,
        metavar="LABEL=LAKE",
        help="a setting's lake, e.g. full=docs/results/ablation/results/lake or k0=local_observability/k0/results/lake "
        "(labels: full, k0, k1, k0_neighbours, k1_neighbours); repeat for each",
    )
    parser.add_argument("--out", required=True, help="output stem: writes STEM.md, STEM.csv")
    parser.add_argument("--figure", required=True, help="PNG of X - Y per n, one panel per metric")
    parser.add_argument("--n", nargs="+", type=int, help="keep these section counts")
    parser.add_argument("--seeds", nargs="+", type=int, help="keep these training seeds")
    add_n_boot(parser)
    parser.add_argument(
        "--permutations", type=int, default=20_000, help="Monte Carlo relabellings per test (default: %(default)s)"
    )
    parser.add_argument(
        "--bootstrap-seed",
        type=int,
        default=0,
        help="seed of the bootstrap and permutation draws (default: %(default)s)",
    )
    parser.set_defaults(func=_observability)


def _observability(args: argparse.Namespace) -> int:
    import polars as pl

    from softarm.config import ARCHS
    from softarm.report.confounds import read_provenance
    from softarm.report.data import final_episodes
    from softarm.report.observability import SETTINGS, check_setting
    from softarm.report.observability_render import write_observability

    if args.permutations < 1:
        raise ValueError(f"--permutations must be at least 1, got {args.permutations}")
    lakes: dict[str, Path] = {}
    for value in args.setting:
        label, lake = labelled_lake("--setting", value)
        if label not in SETTINGS:
            raise ValueError(f"--setting {value!r}: unknown label {label!r} (known: {', '.join(SETTINGS)})")
        if label in lakes:
            raise ValueError(f"--setting {label!r} is given twice")
        lakes[label] = lake
    episodes = {}
    for label, lake in lakes.items():
        try:
            frame = final_episodes(lake).filter(pl.col("arch").is_in(ARCHS))
        except FileNotFoundError:
            raise FileNotFoundError(f"--setting {label}: the lake {lake} has no episodes table") from None
        if args.n:
            frame = frame.filter(pl.col("n").is_in(args.n))
        if args.seeds:
            frame = frame.filter(pl.col("seed").is_in(args.seeds))
        if frame.is_empty():
            raise ValueError(f"--setting {label}: the lake {lake} holds no learner runs at the requested n and seeds")
        check_setting(label, read_provenance(lake))
        episodes[label] = frame
    paths = write_observability(
        episodes,
        {label: str(lake) for label, lake in lakes.items()},
        Path(args.out),
        Path(args.figure),
        n_boot=args.n_boot,
        permutations=args.permutations,
        seed=args.bootstrap_seed,
    )
    print(*paths, sep="\n")
    return 0
