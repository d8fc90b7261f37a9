"""Atomic writes into the lake.

A file is written under a temporary name in ``<root>/.tmp/`` (outside every table's tree,
and not ending in ".parquet", so no reader of a table or of ``<root>/**/*.parquet`` sees it;
polars refuses a table directory holding files of another extension, so the temporary
cannot sit beside the final file), flushed to disk, then moved into place with
``os.replace`` (atomic within one file system). A process killed at any point leaves either
no file or the whole file, plus at worst a temporary; every write first clears the stale
ones (:func:`remove_stale_temporaries`), so they do not pile up while parallel jobs write.
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from softarm.atomic import atomic_write, check_stays_inside, temporary_is_stale
from softarm.lake.schema import TableSpec, check_table

TEMP_DIR = ".tmp"
TEMP_SUFFIX = ".tmp"


def partition_path(root: str | Path, spec: TableSpec, **partition: object) -> Path:
    return Path(root) / spec.partition_dir(**partition)


def write_table(
    root: str | Path, spec: TableSpec, partition: dict[str, object], filename: str, table: pa.Table
) -> Path:
    """Check ``table`` against ``spec`` and write it atomically as ``<partition>/<filename>``.

    An existing file of that name is replaced (re-running a shard overwrites it whole).
    """
    if not filename.endswith(".parquet") or "/" in filename or filename.startswith((".", "_")):
        raise ValueError(f"lake file name must be a plain name ending in .parquet, got {filename!r}")
    table = check_table(spec, table)
    directory = partition_path(root, spec, **partition)
    check_stays_inside(Path(root) / TEMP_DIR, directory / filename)  # before stale temporaries are removed there
    remove_stale_temporaries(root)
    return atomic_write(
        directory / filename,
        lambda handle: pq.write_table(table, handle, compression="zstd"),
        temp_dir=Path(root) / TEMP_DIR,
    )


def remove_stale_temporaries(root: str | Path) -> list[Path]:
    """Delete the temporaries killed writers left in the lake at ``root``; returns what was removed.

    Safe while other jobs write: only temporaries whose writer is gone are removed
    (:func:`softarm.atomic.temporary_is_stale`: a dead pid on this host, or a day untouched).
    """
    stale = sorted(p for p in (Path(root) / TEMP_DIR).glob(f"*{TEMP_SUFFIX}") if p.is_file() and temporary_is_stale(p))
    for path in stale:
        path.unlink(missing_ok=True)
    return stale
