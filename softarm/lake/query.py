"""Reading the lake and the per-cell summary over it (shared with the report).

- :func:`scan` gives a table as a polars LazyFrame (hive partitions as columns);
- :func:`summarize` gives the per-cell metric table of episodes rows;
- :func:`sql` runs DuckDB SQL with the tables registered as ``episodes``, ``steps``, ``training``,
  on a connection that reads those tables and nothing else.
"""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Sequence
from pathlib import Path

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

from softarm.lake.schema import (
    CELL_KEYS,
    INT64_MAX,
    PARTITION_TYPES,
    PLAIN_NAME,
    TABLES,
    partition_schema,
    schema_mismatch,
)
from softarm.stats import wilson_interval

SUMMARY_KEYS = (*CELL_KEYS, "deterministic")
"""Default grouping of :func:`summarize`: one evaluated cell, sampled or mean actions apart."""


def table_files(lake: str | Path, table: str) -> list[Path]:
    """The part files of ``table``: what every reader of the lake reads, and nothing else.

    The table's folder is walked without following a symbolic link. A part file is a regular
    file named ``*.parquet`` (not starting with ``.`` or ``_``) in a ``key=value`` partition of the
    table's keys, holding the table's schema (:func:`softarm.lake.schema.schema_mismatch`). Other
    regular files (Snakemake's ``.snakemake_timestamp``) are not the table's and are left alone.
    Anything else is refused, with a one-line ValueError naming it, before any file is opened:
    a hidden or underscore ``*.parquet`` (a reader globbing the folder would count it), a symbolic
    link (to a file or a folder, inside or outside the lake, or a loop), a FIFO or any other file
    that is not regular, a file that is not in its partition or not of the schema, a partition
    value that is not an integer of int64 where the key is one. A table without a folder has none.
    """
    if table not in TABLES:
        raise ValueError(f"unknown lake table {table!r} (tables: {', '.join(TABLES)})")
    spec = TABLES[table]
    root = Path(lake) / table
    files = []
    for path, mode in _walk(root):
        if stat.S_ISDIR(mode):
            continue
        if stat.S_ISLNK(mode):
            raise ValueError(f"lake file {path}: a symbolic link (the lake holds its own files, not links)")
        if not stat.S_ISREG(mode):
            raise ValueError(f"lake file {path}: {_kind(mode)}, not a regular file")
        if not path.name.endswith(".parquet"):
            continue
        if path.name.startswith((".", "_")):
            raise ValueError(f"lake file {path}: a hidden part file (a part file's name starts with neither . nor _)")
        problem = _partition_problem(spec.partition_keys, path.relative_to(root).parts[:-1])
        if problem is None:
            try:
                problem = schema_mismatch(spec, pq.read_schema(path))
            except (OSError, pa.ArrowException) as err:
                problem = f"not a readable Parquet file ({str(err).strip().splitlines()[0]})"
        if problem:
            raise ValueError(f"lake file {path}: {problem}")
        files.append(path)
    return files


def _walk(root: Path) -> list[tuple[Path, int]]:
    """(path, ``lstat`` mode) of ``root`` and everything below it, in the order of ``sorted`` paths
    (a folder before its contents); a link is listed, never followed. Empty when ``root`` does
    not exist; ``root`` itself must be a folder (the lake above it may be reached by a link)."""
    try:
        mode = root.lstat().st_mode
    except FileNotFoundError:
        return []
    except OSError as err:
        raise ValueError(f"lake folder {root}: cannot be read ({err.strerror})") from None
    if not stat.S_ISDIR(mode):
        what = "a symbolic link" if stat.S_ISLNK(mode) else _kind(mode)
        raise ValueError(f"lake table {root}: {what}, not a folder")
    found, stack = [], [root]
    while stack:
        folder = stack.pop()
        found.append((folder, stat.S_IFDIR))
        try:
            with os.scandir(folder) as entries:
                for entry in entries:
                    mode = _mode(entry)
                    if stat.S_ISDIR(mode):
                        stack.append(Path(entry.path))
                    else:
                        found.append((Path(entry.path), mode))
        except OSError as err:
            raise ValueError(f"lake folder {folder}: cannot be read ({err.strerror})") from None
    return sorted(found)


def _mode(entry: os.DirEntry) -> int:
    """The file type of ``entry`` as ``lstat`` gives it (from the folder listing where it can)."""
    if entry.is_symlink():
        return stat.S_IFLNK
    if entry.is_dir(follow_symlinks=False):
        return stat.S_IFDIR
    if entry.is_file(follow_symlinks=False):
        return stat.S_IFREG
    return entry.stat(follow_symlinks=False).st_mode


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device")):
        if test(mode):
            return name
    return "a block device" if stat.S_ISBLK(mode) else "not a regular file"


def _partition_problem(keys: tuple[str, ...], dirs: tuple[str, ...]) -> str | None:
    """Why a file in the folders ``dirs`` (below the table's) is not in a partition of ``keys``:
    an integer key holds the digits of an int64, a name key a plain name (read as written, no
    percent-decoding that one reader would do and another not)."""
    expected = "/".join(f"{k}=..." for k in keys)
    if len(dirs) != len(keys) or any(not d.startswith(f"{k}=") for k, d in zip(keys, dirs)):
        return f"not in a partition {expected}"
    for key, directory in zip(keys, dirs):
        value = directory.split("=", 1)[1]
        if pa.types.is_integer(PARTITION_TYPES[key]):
            if not _DIGITS.fullmatch(value):
                return f"partition {directory} is not an integer"
            if int(value) > INT64_MAX:
                return f"partition {directory} is beyond int64 (at most {INT64_MAX})"
        elif not PLAIN_NAME.fullmatch(value):
            return f"partition {directory} is not a plain name (letters, digits, _ and -)"
    return None


_DIGITS = re.compile(r"[0-9]+")


def scan(lake: str | Path, table: str) -> pl.LazyFrame:
    """``table`` of the lake at ``lake`` as a LazyFrame of exactly its :func:`table_files`, with
    the partition keys as typed columns after the file's; FileNotFoundError when it has none.

    Polars is given the files, not the folder (which it would glob itself, hidden files and
    linked folders included), and the partition values come from :func:`table_files`' paths
    relative to the table's folder, so a ``key=value`` above the lake is no partition.
    """
    files = table_files(lake, table)
    if not files:
        raise FileNotFoundError(f"lake table {Path(lake) / table} has no Parquet files")
    spec = TABLES[table]
    hive = pl.from_arrow(partition_schema(spec).empty_table()).schema
    columns = pl.from_arrow(spec.schema.empty_table()).schema
    root = Path(lake) / table
    paths = [str(path) for path in files]
    dirs = [path.relative_to(root).parts[:-1] for path in files]
    partitions = pl.DataFrame(
        {_FILE: paths, **{key: [d[i].split("=", 1)[1] for d in dirs] for i, key in enumerate(spec.partition_keys)}}
    ).with_columns(pl.col(key).cast(dtype) for key, dtype in hive.items())
    # The full schema, so files older than a column of ``spec.added`` read it as nulls.
    frame = pl.scan_parquet(
        paths, glob=False, hive_partitioning=False, schema=columns, missing_columns="insert", include_file_paths=_FILE
    )
    return frame.join(partitions.lazy(), on=_FILE, how="left", validate="m:1", maintain_order="left").drop(_FILE)


_FILE = "__softarm_lake_file__"
"""The column of the file each row comes from, while :func:`scan` adds the partition keys."""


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
            # A frame of episodes older than a column of ``EPISODES.added`` may lack it: all null.
            known = part[column].drop_nulls() if column in part.columns else pl.Series([], dtype=pl.Float64)
            values = known.cast(pl.Float64).to_numpy()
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
