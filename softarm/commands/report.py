"""``softarm report``: the workflow's aggregation steps, one subcommand per kind of output.

Every subcommand reads the lake (or the training jobs' files) and writes the paths it is
given, so one Snakemake rule maps to one call. ``--n``/``--seeds``/``--archs`` restrict the
lake to the configured grid (a lake may hold cells of an earlier, larger grid).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from softarm.config import ARCH_PAIRS, ARCHS

FIGURES = ("metric-vs-n", "paper-comparison", "settling-time", "training-curves", "snapshots")


def _filters(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--lake", default="results/lake", help="results lake root (default: %(default)s)")
    parser.add_argument("--archs", nargs="+", help="keep these archs (learners and baselines)")
    parser.add_argument("--n", nargs="+", type=int, help="keep these section counts")
    parser.add_argument("--seeds", nargs="+", type=int, help="keep these training seeds (learners only)")
    parser.add_argument("--n-boot", type=int, default=1000, help="bootstrap draws (default: %(default)s)")


def register(subparsers) -> None:
    parser = subparsers.add_parser("report", help="aggregate the lake into tables and figures")
    sub = parser.add_subparsers(dest="report_command", required=True, metavar="WHAT")

    table = sub.add_parser("table", help="the paper's Table I (scenario1) or II (scenario2_3): .md, .tex, .csv")
    table.add_argument("--which", required=True, choices=("scenario1", "scenario2_3"))
    table.add_argument("--out", required=True, help="output stem: writes STEM.md, STEM.tex, STEM.csv")
    table.add_argument(
        "--mean-action-lake", help="lake of the mean-action episodes: adds the seeds whose mean action succeeds"
    )
    _filters(table)
    table.set_defaults(func=_table)

    improvement = sub.add_parser("improvement", help="P(X beats Y) per n, MAPPO vs PPO by default, and the crossover n")
    improvement.add_argument("--out", required=True, help="output stem: STEM.md, STEM.csv, STEM.json")
    improvement.add_argument("--figure", required=True, help="PNG of P(X better) vs n")
    improvement.add_argument(
        "--pair",
        nargs=2,
        metavar=("X", "Y"),
        choices=ARCHS,
        default=list(ARCH_PAIRS[0]),
        help="P(X beats Y) for two learners (default: %(default)s)",
    )
    _filters(improvement)
    improvement.set_defaults(func=_improvement)

    seeds = sub.add_parser("seeds", help="success of each training seed per (scenario, arch, n): table and strip plot")
    seeds.add_argument("--out", required=True, help="output stem: STEM.md, STEM.csv")
    seeds.add_argument("--figure", required=True, help="PNG path")
    _filters(seeds)
    seeds.set_defaults(func=_seeds)

    aggregate = sub.add_parser(
        "aggregate", help="rliable over runs: IQM, mean, P(X > Y) between archs, performance profiles"
    )
    aggregate.add_argument("--out", required=True, help="output stem: STEM.md, STEM.csv, STEM_improvement.csv")
    aggregate.add_argument("--figure", required=True, help="PNG of the performance profiles")
    aggregate.add_argument("--seed", type=int, default=0, help="bootstrap seed (default: %(default)s)")
    _filters(aggregate)
    aggregate.set_defaults(func=_aggregate)

    efficiency = sub.add_parser(
        "sample-efficiency", help="checkpoint success vs env steps, and the env steps to reach a success level"
    )
    efficiency.add_argument("--curves", default="results/curves", help="lake of the checkpoint evaluations")
    efficiency.add_argument("--out", required=True, help="output stem: STEM.md, STEM.csv")
    efficiency.add_argument("--figure", required=True, help="PNG of the curves")
    efficiency.add_argument("--level", type=float, default=0.9, help="success level (default: %(default)s)")
    _filters(efficiency)
    efficiency.set_defaults(func=_sample_efficiency)

    log_std = sub.add_parser("log-std", help="log-std of every action dimension at every checkpoint of some runs")
    log_std.add_argument("--runs", nargs="+", type=Path, required=True, help="training run folders")
    log_std.add_argument("--out", required=True, help="output stem: STEM.csv, STEM.md")
    log_std.add_argument("--figure", required=True, help="PNG path")
    log_std.set_defaults(func=_log_std)

    figure = sub.add_parser("figure", help="one figure of the report (PNG)")
    figure.add_argument("--which", required=True, choices=FIGURES)
    figure.add_argument("--out", required=True, help="PNG path")
    figure.add_argument("--curves", default="results/curves", help="lake of the checkpoint evaluations")
    figure.add_argument("--config", help="config YAML whose env section gives the target and control_dt")
    figure.add_argument("--snapshot-n", type=int, default=8, help="n of the snapshot episode (default: %(default)s)")
    _filters(figure)
    figure.set_defaults(func=_figure)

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
    compare.add_argument("--n-boot", type=int, default=1000, help="bootstrap draws (default: %(default)s)")
    compare.add_argument(
        "--curves",
        nargs=2,
        metavar=("BASE_CURVES", "OTHER_CURVES"),
        help="both lakes' curves (results/curves): adds P(other reaches --level sooner) per arch",
    )
    compare.add_argument("--level", type=float, default=0.9, help="success level of --curves (default: %(default)s)")
    compare.set_defaults(func=_compare)

    cost = sub.add_parser("training-cost", help="wall time, env steps/s, samples/s per (arch, n)")
    cost.add_argument("--summaries", nargs="+", required=True, help="train_summary.json files")
    cost.add_argument("--benchmarks", nargs="+", required=True, help="Snakemake benchmark TSVs, same order")
    cost.add_argument("--out", required=True, help="output stem: STEM.md, STEM.csv")
    cost.add_argument("--figure", required=True, help="PNG path")
    cost.set_defaults(func=_training_cost)


def _restrict(frame, args, learners_only_seeds: bool = True):
    import polars as pl

    from softarm.config import ARCHS

    if args.archs:
        frame = frame.filter(pl.col("arch").is_in(args.archs))
    if args.n:
        frame = frame.filter(pl.col("n").is_in(args.n))
    if args.seeds:
        keep = pl.col("seed").is_in(args.seeds)
        frame = frame.filter(keep | ~pl.col("arch").is_in(ARCHS) if learners_only_seeds else keep)
    if frame.is_empty():
        raise ValueError(f"no rows of the lake {args.lake} match the requested archs, n and seeds")
    return frame


def _final(args):
    from softarm.report.data import final_episodes

    return _restrict(final_episodes(args.lake), args)


def _table(args) -> int:
    import polars as pl

    from softarm.report.data import final_episodes
    from softarm.report.tables import mean_action_rows, summarise, write_scenario_table

    scenarios = ["nominal"] if args.which == "scenario1" else ["disturbance", "actuator_failure"]
    episodes = _final(args).filter(pl.col("scenario").is_in(scenarios))
    mean_action = None
    if args.mean_action_lake:
        mean_action = mean_action_rows(_restrict(final_episodes(args.mean_action_lake), args))
    rows = summarise(episodes, n_boot=args.n_boot)
    for path in write_scenario_table(rows, args.which, Path(args.out), mean_action):
        print(path)
    return 0


def _improvement(args) -> int:
    from softarm.report import figures
    from softarm.report.tables import improvement, write_improvement

    pair = tuple(args.pair)
    if pair[0] == pair[1]:
        raise ValueError(f"--pair needs two different learners; got {pair[0]!r} twice")
    rows, crossings = improvement(_final(args), n_boot=args.n_boot, pair=pair)
    if not rows:
        raise ValueError(f"the lake holds no (scenario, n) with both {pair[0]} and {pair[1]} evaluations")
    for path in write_improvement(rows, crossings, Path(args.out), pair):
        print(path)
    print(figures.improvement(rows, Path(args.figure), pair))
    return 0


def _seeds(args) -> int:
    from softarm.report import figures
    from softarm.report.tables import per_seed, write_per_seed

    episodes = _final(args)
    rows = per_seed(episodes)
    if not rows:
        raise ValueError(f"the lake {args.lake} holds no learner evaluations")
    for path in write_per_seed(rows, Path(args.out)):
        print(path)
    print(figures.per_seed(rows, Path(args.figure), reference=figures.scripted_reference(episodes)))
    return 0


def _aggregate(args) -> int:
    from softarm.report.aggregate import write_aggregate

    for path in write_aggregate(_final(args), Path(args.out), Path(args.figure), args.n_boot, args.seed):
        print(path)
    return 0


def _sample_efficiency(args) -> int:
    from softarm.report.data import read_table
    from softarm.report.sample_efficiency import write_sample_efficiency

    curves = _restrict(read_table(args.curves, "episodes"), args)
    training = _restrict(read_table(args.lake, "training"), args)
    for path in write_sample_efficiency(curves, training, Path(args.out), Path(args.figure), args.level, args.n_boot):
        print(path)
    return 0


def _log_std(args) -> int:
    from softarm.report.exploration import write_log_std

    for path in write_log_std(args.runs, Path(args.out), Path(args.figure)):
        print(path)
    return 0


def _figure(args) -> int:
    import polars as pl

    from softarm.config import ARCHS
    from softarm.configfile import env_config, load_config
    from softarm.report import figures
    from softarm.report.data import read_table
    from softarm.report.tables import summarise

    env = env_config(load_config(args.config))
    out = Path(args.out)
    if args.which in ("metric-vs-n", "paper-comparison"):
        episodes = _final(args)
        if args.which == "paper-comparison":
            episodes = episodes.filter(pl.col("scenario") == "nominal")
        rows = summarise(episodes, n_boot=args.n_boot)
        path = figures.metric_vs_n(rows, out) if args.which == "metric-vs-n" else figures.paper_comparison(rows, out)
    elif args.which == "settling-time":
        episodes = _final(args).filter(pl.col("scenario") == "disturbance")
        path = figures.settling_time(episodes, env.task.control_dt, out)
    elif args.which == "training-curves":
        training = _restrict(read_table(args.lake, "training"), args)
        curves = _restrict(read_table(args.curves, "episodes"), args)
        path = figures.training_curves(training, curves, out, scripted=_scripted_episodes(args))
    else:
        steps = _restrict(read_table(args.lake, "steps"), args)
        steps = steps.filter((pl.col("scenario") == "nominal") & pl.col("arch").is_in(ARCHS))
        available = sorted(set(steps["n"].to_list()))
        if not available:
            raise ValueError("the lake's steps table holds no nominal episode of ppo or mappo")
        n = args.snapshot_n if args.snapshot_n in available else max(available)
        last = steps.filter(pl.col("n") == n)
        last = last.filter(pl.col("update") == last["update"].max())
        path = figures.snapshots(last, env.task.target, out)
    print(path)
    return 0


def _scripted_episodes(args):
    """The lake's final scripted nominal episodes at the requested n, or None where it has none
    (no episodes table, or no scripted cell): the training-curves figure then draws no reference."""
    import polars as pl

    from softarm.report.data import final_episodes
    from softarm.report.figures import REFERENCE

    if args.archs and REFERENCE not in args.archs:
        return None
    try:
        episodes = final_episodes(args.lake)
    except FileNotFoundError:
        return None
    keep = (pl.col("arch") == REFERENCE) & (pl.col("scenario") == "nominal")
    if args.n:
        keep &= pl.col("n").is_in(args.n)
    scripted = episodes.filter(keep)
    return None if scripted.is_empty() else scripted


def _labelled_lake(option: str, value: str) -> tuple[str, Path]:
    from softarm.report.compare import LABEL

    label, sep, lake = value.partition("=")
    if not sep or not LABEL.fullmatch(label):
        raise ValueError(f"{option} {value!r}: expected LABEL=LAKE with a lower-case LABEL such as fp32=results/lake")
    if not Path(lake).is_dir():
        raise FileNotFoundError(f"{option} lake {lake} does not exist")
    return label, Path(lake)


def _compare(args) -> int:
    import polars as pl

    from softarm.report.compare import compare, write_comparison
    from softarm.report.data import final_episodes

    (base, base_lake), (other, other_lake) = _labelled_lake("--base", args.base), _labelled_lake("--other", args.other)
    if base == other:
        raise ValueError(f"--base and --other have the same label {base!r}")
    episodes = {
        label: final_episodes(lake).filter(pl.col("scenario").is_in(args.scenario))
        for label, lake in ((base, base_lake), (other, other_lake))
    }
    rows = compare(episodes, base, other, n_boot=args.n_boot)
    if not rows:
        raise ValueError(f"the two lakes share no learned (arch, n, seed) cell in scenarios {args.scenario}")
    extra = _sooner_section(args, {base: base_lake, other: other_lake}, base, other) if args.curves else ""
    for path in write_comparison(rows, Path(args.out), Path(args.figure), base, other, args.note, extra):
        print(path)
    return 0


def _sooner_section(args, lakes: dict, base: str, other: str) -> str:
    """The sample-efficiency part of ``report compare`` (its --curves, each beside its lake's training table)."""
    from softarm.report.compare import MIN_SEEDS, compare_sooner, sooner_markdown
    from softarm.report.data import read_table
    from softarm.report.sample_efficiency import checkpoint_scores, steps_to_level

    if not 0.0 < args.level <= 1.0:
        raise ValueError(f"--level must be in (0, 1], got {args.level}")
    per_seed = {}
    for (label, lake), curves in zip(lakes.items(), args.curves):
        if not Path(curves).is_dir():
            raise FileNotFoundError(f"--curves {curves} does not exist")
        scores = checkpoint_scores(read_table(curves, "episodes"), read_table(lake, "training"))
        per_seed[label] = steps_to_level(scores, args.level)
    rows = compare_sooner(per_seed, base, other, n_boot=args.n_boot)
    if not rows:
        raise ValueError(
            f"the curves {args.curves[0]} and {args.curves[1]} share no arch with {MIN_SEEDS} seeds or more at one n"
        )
    return sooner_markdown(rows, base, other, args.level)


def _training_cost(args) -> int:
    from softarm.report import figures
    from softarm.report.tables import training_cost, write_training_cost

    rows = training_cost([Path(p) for p in args.summaries], [Path(p) for p in args.benchmarks])
    for path in write_training_cost(rows, Path(args.out)):
        print(path)
    print(figures.training_cost(rows, Path(args.figure)))
    return 0
