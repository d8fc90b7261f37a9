"""Reading the lake and the per-cell summary over it (shared with the report).

- :func:`scan` gives a table as a polars LazyFrame (hive partitions as columns);
- :func:`summarize` gives the per-cell metric table of episodes rows;
- :func:`sql` runs DuckDB SQL with the tables registered as ``episodes``, ``steps``, ``training``,
  on a connection that reads those tables and nothing else.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

from softarm.lake.schema import CELL_KEYS, PARTITION_TYPES, TABLES, partition_schema, schema_mismatch
from softarm.stats import wilson_interval

SUMMARY_KEYS = (*CELL_KEYS, "deterministic")
"""Default grouping of :func:`summarize`: one evaluated cell, sampled or mean actions apart."""


def table_files(lake: str | Path, table: str) -> list[Path]:
    """The committed Parquet files of ``table`` (temporaries of running writers excluded).

    Each must sit in a ``key=value`` partition of the table's keys and hold the table's schema
    (:func:`softarm.lake.schema.schema_mismatch`); ValueError names the first file that does not,
    so a foreign file in the lake is reported as such instead of failing a reader later.
    """
    if table not in TABLES:
        raise ValueError(f"unknown lake table {table!r} (tables: {', '.join(TABLES)})")
    spec = TABLES[table]
    root = Path(lake) / table
    files = sorted(p for p in root.rglob("*.parquet") if not p.name.startswith((".", "_")))
    for path in files:
        problem = _partition_problem(spec.partition_keys, path.relative_to(root).parts[:-1])
        if problem is None:
            try:
                problem = schema_mismatch(spec, pq.read_schema(path))
            except (OSError, pa.ArrowException) as err:
                problem = f"not a readable Parquet file ({str(err).strip().splitlines()[0]})"
        if problem:
            raise ValueError(f"lake file {path}: {problem}")
    return files


def _partition_problem(keys: tuple[str, ...], dirs: tuple[str, ...]) -> str | None:
    expected = "/".join(f"{k}=..." for k in keys)
    if len(dirs) != len(keys) or any(not d.startswith(f"{k}=") for k, d in zip(keys, dirs)):
        return f"not in a partition {expected}"
    for key, directory in zip(keys, dirs):
        value = directory.split("=", 1)[1]
        if pa.types.is_integer(PARTITION_TYPES[key]) and not value.isdigit():
            return f"partition {directory} is not an integer"
    return None


def scan(lake: str | Path, table: str) -> pl.LazyFrame:
    """``table`` of the lake at ``lake`` as a LazyFrame; FileNotFoundError when it has no file."""
    if not table_files(lake, table):
        raise FileNotFoundError(f"lake table {Path(lake) / table} has no Parquet files")
    spec = TABLES[table]
    hive = pl.from_arrow(partition_schema(spec).empty_table()).schema
    columns = pl.from_arrow(spec.schema.empty_table()).schema
    # The full schema, so files older than a column of ``spec.added`` read it as nulls.
    return pl.scan_parquet(
        Path(lake) / table, hive_partitioning=True, hive_schema=hive, schema=columns, missing_columns="insert"
    )


def unique_episodes(episodes: pl.DataFrame | pl.LazyFrame) -> pl.DataFrame | pl.LazyFrame:
    """``episodes`` with each episode once: one is identified by (cell, ``deterministic``,
    ``eval_seed``, ``episode``) and is the same row wherever it was computed, so rows repeated by
    overlapping evaluations (a learning-curve point and the final evaluation of one checkpoint)
    count once."""
    names = episodes.collect_schema().names()
    identity = [k for k in (*SUMMARY_KEYS, "eval_seed", "episode") if k in names]
    return episodes.unique(subset=identity, keep="first", maintain_order=True)


_MEAN_SD = (
    ("final_distance", "final_distance"),
    ("episode_length", "episode_length"),
    ("mean_action_magnitude", "action_magnitude"),
    ("settling_time", "settling_time"),
    ("saturation", "saturation"),
)
"""Episode columns summarised by mean and sd, and their names in the summary."""


def summarize(episodes: pl.DataFrame | pl.LazyFrame, by: Sequence[str] = SUMMARY_KEYS) -> pl.DataFrame:
    """Per-group metrics of episodes rows (the paper's Tables I-II plus what they omit).

    Columns: the ``by`` keys present, ``episodes``, ``success_rate`` with its Wilson 95 %
    interval ``success_low``/``success_high``, ``final_distance_mean``/``_sd`` [m],
    ``episode_length_mean``/``_sd`` [steps], ``action_magnitude_mean``/``_sd`` [N],
    ``settling_time_mean``/``_sd`` [steps] over the episodes that settled, ``saturation_mean``/``_sd``
    (fraction of force components at the box's edge; null for episodes evaluated before it was
    recorded), ``settled``
    (their count), ``unstable_rate``, ``return_mean``, and ``seeds`` (distinct trainings) where
    a group pools seeds. Standard deviations are sample ones (ddof=1). Episodes repeated by
    overlapping evaluations count once (:func:`unique_episodes`).
    """
    frame = unique_episodes(episodes.lazy()).collect()
    keys = [k for k in by if k in frame.columns]
    pooled = "seed" in frame.columns and "seed" not in keys  # seeds pooled in a group: say how many
    groups = frame.partition_by(keys, as_dict=True, maintain_order=True) if keys else {(): frame}
    rows = []
    for key, part in sorted(groups.items()):
        # numpy, not polars' group_by: its sums split by thread count, and a table must not depend
        # on how many cores the job that wrote it had.
        row = dict(zip(keys, key), episodes=part.height)
        if pooled:
            row["seeds"] = part["seed"].n_unique()
        row["successes"] = int(part["success"].sum())
        row["success_rate"] = row["successes"] / part.height
        for column, name in _MEAN_SD:
            values = part[column].drop_nulls().cast(pl.Float64).to_numpy()
            row[f"{name}_mean"] = float(values.mean()) if values.size else None
            row[f"{name}_sd"] = float(values.std(ddof=1)) if values.size > 1 else None
        row["settled"] = part["settling_time"].count()
        row["unstable_rate"] = float(part["unstable"].mean())
        row["return_mean"] = float(part["return"].cast(pl.Float64).to_numpy().mean())
        rows.append(row)
    floats = {f"{n}_{s}": pl.Float64 for _, n in _MEAN_SD for s in ("mean", "sd")}
    if rows:
        out = pl.DataFrame(rows, schema_overrides=floats)
    else:  # nothing matched: the same columns, no rows
        ints = ("episodes", *(["seeds"] if pooled else []), "successes")
        out = pl.DataFrame(
            schema={
                **frame.select(keys).schema,
                **dict.fromkeys(ints, pl.Int64),
                "success_rate": pl.Float64,
                **floats,
                "settled": pl.Int64,
                "unstable_rate": pl.Float64,
                "return_mean": pl.Float64,
            }
        )
    low, high = wilson_interval(out["successes"].to_numpy(), out["episodes"].to_numpy())
    return out.with_columns(success_low=pl.Series(low), success_high=pl.Series(high)).select(
        *keys,
        "episodes",
        *(["seeds"] if pooled else []),
        "success_rate",
        "success_low",
        "success_high",
        "final_distance_mean",
        "final_distance_sd",
        "episode_length_mean",
        "episode_length_sd",
        "action_magnitude_mean",
        "action_magnitude_sd",
        "settling_time_mean",
        "settling_time_sd",
        "saturation_mean",
        "saturation_sd",
        "settled",
        "unstable_rate",
        "return_mean",
    )


def lake_summary(lake: str | Path, where: str | None = None, by: Sequence[str] = SUMMARY_KEYS) -> pl.DataFrame:
    """:func:`summarize` of the lake's episodes, filtered first by the SQL expression ``where``.

    ``by`` and ``where`` are checked against the table's columns first (``where`` on an empty
    frame of them): a ValueError names an unknown column, a type mismatch or a subquery.
    """
    frame = scan(lake, "episodes")
    schema = frame.collect_schema()
    unknown = [k for k in by if k not in schema]
    if unknown:
        raise ValueError(f"--by: unknown column {unknown[0]!r} (columns: {', '.join(schema.names())})")
    if where:
        try:
            expr = pl.sql_expr(where)
            pl.DataFrame(schema=schema).lazy().filter(expr).collect()
        except Exception as err:  # polars raises several error types for a bad expression
            raise ValueError(f"bad --where expression {where!r}: {_where_problem(err, schema.names())}") from None
        frame = frame.filter(expr)
    return summarize(frame, by)


def _where_problem(err: Exception, columns: list[str]) -> str:
    reason = (str(err).strip().splitlines() or [type(err).__name__])[0]
    if "_POLARS_TMP_SQL" in reason:  # how polars fails on a subquery it cannot resolve
        return "subqueries are not supported"
    if isinstance(err, pl.exceptions.ColumnNotFoundError):
        return f"{reason.split(';')[0]} (columns: {', '.join(columns)})"
    return reason


SQL_LOCKDOWN = (
    "SET enable_external_access = false",  # no file, URL, database or extension: refused by DuckDB itself
    "SET python_enable_replacements = false",  # no Python object of the process as a table either
    "SET lock_configuration = true",  # and no SET or RESET undoes the two
)


def sql(lake: str | Path, query: str) -> pl.DataFrame:
    """Run DuckDB SQL over the lake: the tables ``episodes``, ``steps``, ``training``, and nothing else.

    The tables are pyarrow datasets of the checked files (:func:`table_files`), so pyarrow, not
    DuckDB, reads them; the connection (in memory) then has every external access switched off
    and its configuration locked. ``read_csv``, ``COPY ... TO``, ``ATTACH``, ``INSTALL`` and the
    like raise a one-line ValueError and touch nothing. A table without files is empty.
    """
    import duckdb
    import pyarrow.dataset as ds

    root = Path(lake)
    if not root.is_dir():
        raise FileNotFoundError(f"lake {root} does not exist")
    datasets = {}
    for name, spec in TABLES.items():
        keys = partition_schema(spec)
        datasets[name] = ds.dataset(
            [str(p) for p in table_files(root, name)],
            schema=pa.schema([*spec.schema, *keys]),
            format="parquet",
            partitioning=ds.partitioning(keys, flavor="hive"),
            partition_base_dir=str(root / name),
        )
    con = duckdb.connect()
    try:
        for name, dataset in datasets.items():
            con.register(name, dataset)
        for statement in SQL_LOCKDOWN:
            con.execute(statement)
        relation = con.sql(query)
        return pl.DataFrame() if relation is None else pl.from_arrow(relation.to_arrow_table())
    except duckdb.Error as err:
        raise ValueError(f"SQL error: {str(err).strip().splitlines()[0]}") from None
    finally:
        con.close()


def format_frame(frame: pl.DataFrame, float_precision: int = 4) -> str:
    """A whole frame as a text table (all rows and columns)."""
    with pl.Config(
        tbl_rows=-1,
        tbl_cols=-1,
        fmt_str_lengths=80,
        float_precision=float_precision,
        tbl_width_chars=1000,
        tbl_hide_dataframe_shape=True,
        tbl_hide_column_data_types=True,
    ):
        return str(frame)
