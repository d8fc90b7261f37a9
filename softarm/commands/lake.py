"""``softarm lake``: summary, SQL and training ingest over the results lake."""

from __future__ import annotations

import argparse
from pathlib import Path

from softarm.layout import RUNS, WorkflowDir


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("lake", help="query the results lake (summary, sql) and ingest training metrics")
    sub = p.add_subparsers(dest="lake_command", required=True, metavar="ACTION")

    s = sub.add_parser("summary", help="per-cell metric table of the episodes table")
    s.add_argument("--lake", type=Path, default=WorkflowDir().lake, help="lake root (default: %(default)s)")
    s.add_argument("--where", help="SQL filter on episodes rows, e.g. \"scenario = 'nominal' AND n >= 4\"")
    s.add_argument("--by", help="comma-separated grouping keys (default arch,n,seed,scenario,update,deterministic)")
    s.add_argument("--format", choices=("table", "csv", "json"), default="table")
    s.set_defaults(func=run_summary)

    q = sub.add_parser(
        "sql",
        help="run DuckDB SQL over the tables episodes, steps, training (read only: "
        "no other file, database or extension is reachable)",
    )
    q.add_argument("query")
    q.add_argument("--lake", type=Path, default=WorkflowDir().lake, help="lake root (default: %(default)s)")
    q.add_argument("--format", choices=("table", "csv", "json"), default="table")
    q.set_defaults(func=run_sql)

    t = sub.add_parser(
        "ingest-training",
        help="copy a run's metrics.parquet into LAKE/training/ and its provenance into LAKE/provenance/",
    )
    t.add_argument(
        "--run", type=Path, required=True, help="training run directory (holds metrics.parquet, train_summary.json)"
    )
    t.add_argument("--arch", required=True, help="the run's learner")
    t.add_argument("--n", type=int, required=True, help="the run's sections")
    t.add_argument("--seed", type=int, required=True, help="the run's training seed")
    t.add_argument("--out", type=Path, default=WorkflowDir().lake, help="lake root (default: %(default)s)")
    t.set_defaults(func=run_ingest)

    m = sub.add_parser("log-mlflow", help="log every evaluated cell of the lakes to MLflow, nested under its training")
    m.add_argument("--lake", type=Path, action="append", required=True, help="lake root (repeatable)")
    m.add_argument(
        "--runs",
        default=RUNS,
        help=f"training run directory of a cell, a pattern of arch, n, seed (default {RUNS})",
    )
    m.add_argument("--out", type=Path, required=True, help="JSON list of the logged runs (written last)")
    m.set_defaults(func=run_log_mlflow)


def _unprintable(frame, fmt: str) -> str | None:
    """Why ``frame`` cannot be written as ``fmt``, naming the first column that cannot; None if it can.

    CSV holds no nested values (a list, array or struct column, such as steps.nodes) and no bytes;
    polars' JSON writer holds no bytes (a BLOB) at any depth (it panics on one)."""
    import polars as pl

    def holds_bytes(dtype) -> bool:
        if dtype == pl.Binary:
            return True
        if isinstance(dtype, (pl.List, pl.Array)):
            return holds_bytes(dtype.inner)
        if isinstance(dtype, pl.Struct):
            return any(holds_bytes(field.dtype) for field in dtype.fields)
        return False

    for name, dtype in frame.schema.items():
        if fmt == "csv" and (dtype.is_nested() or holds_bytes(dtype)):
            return f"--format csv cannot hold column {name!r} of type {dtype}: use --format json or table"
        if fmt == "json" and holds_bytes(dtype):
            return (
                f"--format json cannot hold column {name!r} of type {dtype} (a BLOB): use --format table, "
                f"or hex() or base64() in the query"
            )
    return None


def _print(frame, fmt: str) -> None:
    import polars as pl

    from softarm.lake.query import format_frame

    problem = _unprintable(frame, fmt)
    if problem:
        raise ValueError(problem)
    try:
        text = frame.write_csv() if fmt == "csv" else frame.write_json() + "\n" if fmt == "json" else None
    except pl.exceptions.PolarsError as err:  # a type the writer has no text for
        raise ValueError(f"--format {fmt} cannot hold the result: {_first_line(err)}") from None
    print(format_frame(frame) if text is None else text, end="" if text is not None else "\n")


def _first_line(err: BaseException) -> str:
    return (str(err).strip().splitlines() or [type(err).__name__])[0]


def run_summary(args: argparse.Namespace) -> int:
    import polars as pl

    from softarm.lake.summary import SUMMARY_KEYS, lake_summary

    by = tuple(k.strip() for k in args.by.split(",")) if args.by else SUMMARY_KEYS
    try:
        summary = lake_summary(args.lake, args.where, by)
    except pl.exceptions.PolarsError as err:
        if not args.where:
            raise
        # The expression checks against the columns' types; a cast fails only on the rows' values.
        raise ValueError(f"--where {args.where!r} fails on the lake's rows: {_first_line(err)}") from None
    _print(summary, args.format)
    return 0


def run_sql(args: argparse.Namespace) -> int:
    import polars as pl

    from softarm.lake.query import sql

    try:
        result = sql(args.lake, args.query)
    except pl.exceptions.PolarsError as err:  # DuckDB answered with a type polars cannot hold
        raise ValueError(f"the query's result cannot be read: {_first_line(err)}") from None
    _print(result, args.format)
    return 0


def run_ingest(args: argparse.Namespace) -> int:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from softarm.config import ARCHS, SEED_MAX
    from softarm.envs.core import check_n_sections
    from softarm.lake.io import write_table
    from softarm.lake.schema import PROVENANCE, TRAINING
    from softarm.rl.provenance import from_summary
    from softarm.rl.rundir import RunDir

    check_n_sections(args.n)
    if args.arch not in ARCHS:
        raise ValueError(f"--arch must be one of {', '.join(ARCHS)}; got {args.arch!r}")
    if not 0 <= args.seed <= SEED_MAX:
        raise ValueError(f"--seed must be in 0..{SEED_MAX}, got {args.seed}")
    run = RunDir(args.run)
    if not run.metrics.is_file():
        raise FileNotFoundError(f"training metrics {run.metrics} do not exist")
    summary = run.read_summary()
    if summary is None:
        raise FileNotFoundError(f"training summary {run.summary} does not exist or is not JSON")
    partition = {"arch": args.arch, "n": args.n, "seed": args.seed}
    # The labels become the partition: a run filed under another learner's would count as its seeds.
    recorded = {key: summary.get(key, "none") for key in partition}
    if recorded != partition:
        key = next(key for key in partition if recorded[key] != partition[key])
        raise ValueError(
            f"training summary {run.summary} is of arch={recorded['arch']} n={recorded['n']} "
            f"seed={recorded['seed']}, not --{key} {partition[key]}"
        )
    table = pq.read_table(run.metrics)
    path = write_table(args.out, TRAINING, partition, "part-0.parquet", table)
    provenance = pa.Table.from_pylist([from_summary(summary)], schema=PROVENANCE.schema)
    write_table(args.out, PROVENANCE, partition, "part-0.parquet", provenance)
    print(f"training: {path} ({table.num_rows} updates), its provenance beside it")
    return 0


def run_log_mlflow(args: argparse.Namespace) -> int:
    """One process logs every evaluation of a workflow: one store connection instead of one
    per evaluation job, and no two jobs contending for the SQLite file."""
    import json

    from softarm.atomic import write_text
    from softarm.config import BASELINES
    from softarm.lake.query import scan
    from softarm.lake.schema import CELL_KEYS
    from softarm.lake.summary import SUMMARY_KEYS, summarize
    from softarm.rl.rundir import RunDir
    from softarm.tracking import ensure_training_run, log_cell_summary

    logged, parents = [], {}
    for lake in args.lake:
        keys = (*SUMMARY_KEYS, "eval_seed")
        for row in summarize(scan(lake, "episodes"), by=keys).iter_rows(named=True):
            cell = {k: row[k] for k in CELL_KEYS}
            partition = Path(lake, "episodes", *(f"{k}={cell[k]}" for k in CELL_KEYS))
            baseline = cell["arch"] in BASELINES
            # A training the store missed (down, or another store) is logged first from its files.
            run_dir = args.runs.format(**cell)
            if not baseline and run_dir not in parents:
                parents[run_dir] = ensure_training_run(RunDir(run_dir))
            parent = None if baseline else parents[run_dir]
            run_id = log_cell_summary(
                row, cell, partition, parent, params={"episodes": row["episodes"], "eval_seed": row["eval_seed"]}
            )
            logged.append(
                {"partition": str(partition), "eval_seed": row["eval_seed"], "run_id": run_id, "parent_run_id": parent}
            )
    write_text(args.out, json.dumps(logged, indent=1) + "\n")
    print(f"{len(logged)} evaluation runs logged -> {args.out}")
    return 0
