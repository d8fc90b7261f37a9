"""``softarm report compare``: two lakes of one grid that differ in one factor, per (scenario,
arch, n) (:mod:`softarm.report.compare`), with what else differs between their runs
(:mod:`softarm.report.confounds`) under the table."""

from __future__ import annotations

import argparse
from pathlib import Path

from softarm.commands import add_n_boot, labelled_lake
from softarm.config import ARCHS
from softarm.rl.provenance import COMPARED_FACTORS


def register(sub) -> None:
    """Adds ``compare`` to the subparsers ``sub`` of ``softarm report``."""
    compare = sub.add_parser(
        "compare", help="two lakes of one grid that differ in one factor (fp32/bf16, budgets), per (scenario, arch, n)"
    )
    compare.add_argument(
        "--base", required=True, metavar="LABEL=LAKE", help="the reference lake, e.g. fp32=study/fp32/results/lake"
    )
    compare.add_argument(
        "--other", required=True, metavar="LABEL=LAKE", help="the lake compared with it, e.g. bf16=..."
    )
    compare.add_argument("--scenario", nargs="+", default=["nominal"], help="scenarios compared (default: %(default)s)")
    compare.add_argument("--out", required=True, help="output stem: STEM.md, STEM.csv")
    compare.add_argument("--figure", required=True, help="PNG path")
    compare.add_argument("--note", default="", help="a line appended to the Markdown table (how it was run)")
    compare.add_argument(
        "--factor",
        default="config_hash",
        choices=COMPARED_FACTORS,
        help="the recorded key the two lakes are meant to differ in; every other recorded difference is "
        "listed under the table (default: %(default)s, a training setting)",
    )
    add_n_boot(compare)
    compare.add_argument(
        "--curves",
        nargs=2,
        metavar=("BASE_CURVES", "OTHER_CURVES"),
        help="both lakes' curves (results/curves): adds P(other reaches --level sooner) per arch",
    )
    compare.add_argument("--level", type=float, default=0.9, help="success level of --curves (default: %(default)s)")
    compare.set_defaults(func=_compare)


def _compare(args: argparse.Namespace) -> int:
    import polars as pl

    from softarm.report.compare import compare, sooner_section, write_comparison
    from softarm.report.data import final_episodes

    (base, base_lake), (other, other_lake) = labelled_lake("--base", args.base), labelled_lake("--other", args.other)
    if base == other:
        raise ValueError(f"--base and --other have the same label {base!r}")
    episodes = {
        label: final_episodes(lake).filter(pl.col("scenario").is_in(args.scenario))
        for label, lake in ((base, base_lake), (other, other_lake))
    }
    rows = compare(episodes, base, other, n_boot=args.n_boot)
    if not rows:
        raise ValueError(f"the two lakes share no learned (arch, n, seed) cell in scenarios {args.scenario}")
    extra = ""
    if args.curves:
        if not 0.0 < args.level <= 1.0:
            raise ValueError(f"--level must be in (0, 1], got {args.level}")
        for curves in args.curves:
            if not Path(curves).is_dir():
                raise FileNotFoundError(f"--curves {curves} does not exist")
        lakes = {base: (base_lake, Path(args.curves[0])), other: (other_lake, Path(args.curves[1]))}
        extra = sooner_section(lakes, args.level, n_boot=args.n_boot)
    extra = "\n\n".join(
        part for part in (extra, _lake_notes(episodes, {base: base_lake, other: other_lake}, args.factor)) if part
    )
    print(*write_comparison(rows, Path(args.out), Path(args.figure), base, other, args.note, extra), sep="\n")
    return 0


def _lake_notes(episodes: dict, lakes: dict, factor: str) -> str:
    """What else differs, per arch, between the runs of two labelled lakes compared for ``factor``."""
    from softarm.report.confounds import confound_note, differences, read_provenance, run_records

    (base, other), lines = list(lakes), []
    provenance = {label: read_provenance(lake) for label, lake in lakes.items()}
    archs = sorted(set(episodes[base]["arch"].to_list()) & set(episodes[other]["arch"].to_list()) & set(ARCHS))
    for arch in archs:
        x, y = (run_records(provenance[label], episodes[label], arch) for label in (other, base))
        lines.append(f"- {arch}: {confound_note(other, base, factor, differences(x, y, {factor}))}")
    return "\n".join(["**What else differs** between the two lakes' runs (their recorded provenance):", *lines])
