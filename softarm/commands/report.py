"""``softarm report``: the workflow's aggregation steps, one subcommand per analysis.

Each subcommand is one analysis of :mod:`softarm.report`: it reads the lake (or the training
jobs' files) and writes the analysis' table(s) (``--out STEM``) and figure (``--figure PNG``) at
the paths it is given, so one Snakemake rule maps to one call. ``--n``/``--seeds``/``--archs``
restrict the lake to the configured grid (a lake may hold cells of an earlier, larger grid);
``--seed``/``--seeds`` always mean training seeds, the bootstraps' own is ``--bootstrap-seed``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from softarm.commands import add_n_boot, report_compare, report_observability
from softarm.config import ARCH_PAIRS, ARCHS
from softarm.layout import WorkflowDir


def _filters(parser: argparse.ArgumentParser, n_boot: bool = True) -> None:
    parser.add_argument("--lake", default=str(WorkflowDir().lake), help="results lake root (default: %(default)s)")
    parser.add_argument("--archs", nargs="+", help="keep these archs (learners and baselines)")
    parser.add_argument("--n", nargs="+", type=int, help="keep these section counts")
    parser.add_argument("--seeds", nargs="+", type=int, help="keep these training seeds (learners only)")
    if n_boot:
        add_n_boot(parser)


def _writes(parser: argparse.ArgumentParser, stem: str | None, figure: str = "PNG path") -> None:
    """--out STEM (``stem`` says which files; None: a figure only) and --figure PNG."""
    if stem:
        parser.add_argument("--out", required=True, help=f"output stem: {stem}")
    parser.add_argument("--figure", required=True, help=figure)


def _curves(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--curves", default=str(WorkflowDir().curves), help="lake of the checkpoint evaluations")


def _env_config(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--config", help=f"config YAML whose env section gives {what}")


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
    _writes(improvement, "STEM.md, STEM.csv, STEM.json", "PNG of P(X better) vs n")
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
    _writes(seeds, "STEM.md, STEM.csv")
    _filters(seeds, n_boot=False)
    seeds.set_defaults(func=_seeds)

    aggregate = sub.add_parser(
        "aggregate", help="rliable over runs: IQM, mean, P(X > Y) between archs, performance profiles"
    )
    _writes(aggregate, "STEM.md, STEM.csv, STEM_improvement.csv", "PNG of the performance profiles")
    aggregate.add_argument(
        "--bootstrap-seed", type=int, default=0, help="seed of the bootstrap draws (default: %(default)s)"
    )
    aggregate.add_argument(
        "--mean-action-lake",
        help="lake of the learners' mean-action episodes: each learner meets the (deterministic) scripted "
        "controller by its mean action instead of its sampled actions",
    )
    _filters(aggregate)
    aggregate.set_defaults(func=_aggregate)

    efficiency = sub.add_parser(
        "sample-efficiency", help="checkpoint success vs env steps, and the env steps to reach a success level"
    )
    _curves(efficiency)
    _writes(efficiency, "STEM.md, STEM.csv", "PNG of the curves")
    efficiency.add_argument("--level", type=float, default=0.9, help="success level (default: %(default)s)")
    _filters(efficiency)
    efficiency.set_defaults(func=_sample_efficiency)

    log_std = sub.add_parser("log-std", help="log-std of every action dimension at every checkpoint of some runs")
    log_std.add_argument("--runs", nargs="+", type=Path, required=True, help="training run folders")
    _writes(log_std, "STEM.csv, STEM.md")
    log_std.set_defaults(func=_log_std)

    curves = sub.add_parser(
        "training-curves", help="mean return, entropy and checkpoint success vs update, per n (Fig. 4)"
    )
    _writes(curves, None)
    _curves(curves)
    _filters(curves, n_boot=False)
    curves.set_defaults(func=_training_curves)

    vs_n = sub.add_parser("metric-vs-n", help="every metric of Tables I and II vs n, per scenario")
    _writes(vs_n, None)
    _filters(vs_n)
    vs_n.set_defaults(func=_metric_vs_n)

    paper = sub.add_parser("paper-comparison", help="Table I beside the paper's published numbers")
    _writes(paper, None)
    _filters(paper)
    paper.set_defaults(func=_paper_comparison)

    snapshots = sub.add_parser("snapshots", help="the rod at successive times of a nominal episode (Fig. 3a)")
    _writes(snapshots, None)
    _env_config(snapshots, "the target")
    snapshots.add_argument("--snapshot-n", type=int, default=8, help="n of the snapshot episode (default: %(default)s)")
    _filters(snapshots, n_boot=False)
    snapshots.set_defaults(func=_snapshots)

    settling = sub.add_parser("settling-time", help="Scenario 2: settling time after the impulse vs n")
    _writes(settling, None)
    _env_config(settling, "control_dt")
    _filters(settling, n_boot=False)
    settling.set_defaults(func=_settling_time)

    report_compare.register(sub)

    cost = sub.add_parser("training-cost", help="wall time, env steps/s, samples/s per (arch, n)")
    cost.add_argument("--summaries", nargs="+", required=True, help="train_summary.json files")
    cost.add_argument("--benchmarks", nargs="+", required=True, help="Snakemake benchmark TSVs, same order")
    _writes(cost, "STEM.md, STEM.csv")
    cost.set_defaults(func=_training_cost)
    report_observability.register(sub)
    from softarm.commands import report_workspace  # it imports this module's option helpers

    report_workspace.register(sub)


def _print_paths(paths) -> None:
    print(*paths, sep="\n")


def _restrict(frame, args):
    """``frame`` in the grid of ``--archs``, ``--n`` and ``--seeds`` (a baseline has no training seed)."""
    import polars as pl

    if args.archs:
        frame = frame.filter(pl.col("arch").is_in(args.archs))
    if args.n:
        frame = frame.filter(pl.col("n").is_in(args.n))
    if args.seeds:
        keep = pl.col("seed").is_in(args.seeds)
        frame = frame.filter(keep | ~pl.col("arch").is_in(ARCHS))
    if frame.is_empty():
        raise ValueError(f"no rows of the lake {args.lake} match the requested archs, n and seeds")
    return frame


def _final(args):
    from softarm.report.data import final_episodes

    return _restrict(final_episodes(args.lake), args)


def _table(args) -> int:
    import polars as pl

    from softarm.report.data import final_episodes
    from softarm.report.scenario_tables import mean_action_rows, summarise, write_scenario_table

    scenarios = ["nominal"] if args.which == "scenario1" else ["disturbance", "actuator_failure"]
    episodes = _final(args).filter(pl.col("scenario").is_in(scenarios))
    mean_action = None
    if args.mean_action_lake:
        mean_action = mean_action_rows(_restrict(final_episodes(args.mean_action_lake), args))
    rows = summarise(episodes, n_boot=args.n_boot)
    _print_paths(write_scenario_table(rows, args.which, Path(args.out), mean_action))
    return 0


def _improvement(args) -> int:
    from softarm.report.improvement import improvement, improvement_figure, write_improvement

    pair = tuple(args.pair)
    if pair[0] == pair[1]:
        raise ValueError(f"--pair needs two different learners; got {pair[0]!r} twice")
    rows, crossings = improvement(_final(args), n_boot=args.n_boot, pair=pair)
    if not rows:
        raise ValueError(f"the lake holds no (scenario, n) with both {pair[0]} and {pair[1]} evaluations")
    _print_paths(write_improvement(rows, crossings, Path(args.out), pair))
    print(improvement_figure(rows, Path(args.figure), pair))
    return 0


def _seeds(args) -> int:
    from softarm.report.plotting import scripted_reference
    from softarm.report.seeds import per_seed, per_seed_figure, write_per_seed

    episodes = _final(args)
    rows = per_seed(episodes)
    if not rows:
        raise ValueError(f"the lake {args.lake} holds no learner evaluations")
    _print_paths(write_per_seed(rows, Path(args.out)))
    print(per_seed_figure(rows, Path(args.figure), reference=scripted_reference(episodes)))
    return 0


def _aggregate(args) -> int:
    import polars as pl

    from softarm.report.aggregate import write_aggregate
    from softarm.report.confounds import pair_notes, read_provenance
    from softarm.report.data import final_episodes
    from softarm.report.labels import REFERENCE

    episodes, mean_action = _final(args), None
    if args.mean_action_lake:
        mean_action = _restrict(final_episodes(args.mean_action_lake), args)
    learners = [arch for arch in ARCHS if arch in set(episodes["arch"].to_list())]
    provenance = read_provenance(args.lake)
    scripted = episodes.filter(pl.col("arch") == REFERENCE)
    against_reference = episodes if mean_action is None else pl.concat([mean_action, scripted], how="diagonal")
    notes = pair_notes(provenance, episodes, ARCH_PAIRS)
    reference_notes = pair_notes(provenance, against_reference, [(arch, REFERENCE) for arch in learners])
    notes = "\n".join([notes, *reference_notes.splitlines()[1:]]) if notes else reference_notes
    paths = write_aggregate(
        episodes, Path(args.out), Path(args.figure), args.n_boot, args.bootstrap_seed, notes, mean_action
    )
    _print_paths(paths)
    return 0


def _sample_efficiency(args) -> int:
    from softarm.report.data import read_table
    from softarm.report.sample_efficiency import write_sample_efficiency

    curves = _restrict(read_table(args.curves, "episodes"), args)
    training = _restrict(read_table(args.lake, "training"), args)
    _print_paths(write_sample_efficiency(curves, training, Path(args.out), Path(args.figure), args.level, args.n_boot))
    return 0


def _log_std(args) -> int:
    from softarm.report.exploration import write_log_std

    _print_paths(write_log_std(args.runs, Path(args.out), Path(args.figure)))
    return 0


def _training_curves(args) -> int:
    from softarm.report.data import read_table, scripted_nominal
    from softarm.report.labels import REFERENCE
    from softarm.report.training import training_curves

    training = _restrict(read_table(args.lake, "training"), args)
    curves = _restrict(read_table(args.curves, "episodes"), args)
    scripted = None if args.archs and REFERENCE not in args.archs else scripted_nominal(args.lake, args.n)
    print(training_curves(training, curves, Path(args.figure), scripted=scripted))
    return 0


def _metric_vs_n(args) -> int:
    from softarm.report.scenario_tables import metric_vs_n, summarise

    print(metric_vs_n(summarise(_final(args), n_boot=args.n_boot), Path(args.figure)))
    return 0


def _paper_comparison(args) -> int:
    import polars as pl

    from softarm.report.scenario_tables import paper_comparison, summarise

    episodes = _final(args).filter(pl.col("scenario") == "nominal")
    print(paper_comparison(summarise(episodes, n_boot=args.n_boot), Path(args.figure)))
    return 0


def _settling_time(args) -> int:
    import polars as pl

    from softarm.configfile import env_config, load_config
    from softarm.report.physical import settling_time

    control_dt = env_config(load_config(args.config)).task.control_dt
    episodes = _final(args).filter(pl.col("scenario") == "disturbance")
    print(settling_time(episodes, control_dt, Path(args.figure)))
    return 0


def _snapshots(args) -> int:
    from softarm.configfile import env_config, load_config
    from softarm.report.data import read_table
    from softarm.report.physical import snapshot_steps, snapshots

    target = env_config(load_config(args.config)).task.target
    steps = _restrict(read_table(args.lake, "steps"), args)
    print(snapshots(snapshot_steps(steps, args.snapshot_n), target, Path(args.figure)))
    return 0


def _training_cost(args) -> int:
    from softarm.report.training import training_cost, training_cost_figure, write_training_cost

    rows = training_cost([Path(p) for p in args.summaries], [Path(p) for p in args.benchmarks])
    _print_paths(write_training_cost(rows, Path(args.out)))
    print(training_cost_figure(rows, Path(args.figure)))
    return 0
