"""Reading the lake (shared with the report; its summaries are :mod:`softarm.lake.summary`).

- :func:`table_files` checks which files make a table, and :func:`scan` gives the table as a
  polars LazyFrame of exactly those (hive partitions as columns);
- :func:`sql` runs DuckDB SQL with the tables registered as ``episodes``, ``steps``, ``training``,
  on a connection that reads those tables and nothing else.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

from softarm.lake.schema import (
    INT64_MAX,
    PARTITION_TYPES,
    PLAIN_NAME,
    TABLES,
    partition_schema,
    schema_mismatch,
)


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
    value that is not the canonical text of an int64 (``n=2``; not ``n=02``, ``n=+2``, ``seed=1.0``)
    where the key is one. A table without a folder has none.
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
    an integer key holds an int64 as str() writes it, a name key a plain name (read as written, no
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
            if value != str(int(value)):  # n=02 beside n=2 would be a second name for one cell
                return f"partition {directory} is not the canonical text of its value ({key}={int(value)})"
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
