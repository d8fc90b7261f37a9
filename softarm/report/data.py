"""Reading the results lake (hive-partitioned Parquet, see :mod:`softarm.lake.schema`).

The workflow keeps two lakes of the same layout: ``results/lake`` (final-checkpoint and
baseline evaluations, training metrics) and ``results/curves`` (the evaluation of every
checkpoint for the learning curves), so the nominal evaluation of the last checkpoint in
both never lands in one partition twice.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from softarm.lake.query import scan
from softarm.report.labels import REFERENCE


def read_table(root: str | Path, table: str) -> pl.DataFrame:
    """Every file of one lake table, with the partition keys as columns."""
    frame = scan(root, table).collect()
    casts = {key: pl.Int64 for key in ("n", "seed", "update") if key in frame.columns}
    casts.update({key: pl.Utf8 for key in ("arch", "scenario") if key in frame.columns})
    return frame.with_columns([pl.col(k).cast(t) for k, t in casts.items()])


def final_episodes(root: str | Path) -> pl.DataFrame:
    """Episodes of the last evaluated update of each (arch, n, seed, scenario)."""
    episodes = read_table(root, "episodes")
    last = episodes.group_by(["arch", "n", "seed", "scenario"]).agg(pl.col("update").max().alias("_last"))
    return (
        episodes.join(last, on=["arch", "n", "seed", "scenario"])
        .filter(pl.col("update") == pl.col("_last"))
        .drop("_last")
    )


def seed_groups(frame: pl.DataFrame, column: str) -> list[np.ndarray]:
    """Per-seed arrays of ``column`` (the input of the two-level bootstrap)."""
    return [
        part[column].cast(pl.Float64).to_numpy() for _, part in sorted(frame.group_by("seed"), key=lambda kv: kv[0][0])
    ]


def scripted_nominal(root: str | Path, ns: list[int] | None = None) -> pl.DataFrame | None:
    """The final scripted nominal episodes of the lake at ``root`` (at the n of ``ns``; all: None),
    or None where it has none (no episodes table, or no scripted cell)."""
    try:
        episodes = final_episodes(root)
    except FileNotFoundError:
        return None
    keep = (pl.col("arch") == REFERENCE) & (pl.col("scenario") == "nominal")
    if ns:
        keep &= pl.col("n").is_in(ns)
    scripted = episodes.filter(keep)
    return None if scripted.is_empty() else scripted
