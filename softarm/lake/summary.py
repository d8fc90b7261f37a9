"""The lake's episodes reduced per group: run scores and the per-cell summary.

- :func:`scores`: per run (scenario, arch, n, seed) or checkpoint (..., update), the mean of each
  of :data:`softarm.metrics.RUN_SCORES` (or of the metrics it is given) over its episodes: what
  rliable ranks, the learning curves plot and the workspace analysis averages;
- :func:`summarize`: per cell, the full summary behind Tables I and II, ``softarm lake summary``
  and the MLflow evaluations (Wilson interval, mean and sd of every metric, ...);
- :func:`lake_summary`: :func:`summarize` of a lake, filtered by SQL.

The two sum in different orders (polars' group aggregation; numpy per group, see
:func:`summarize`), so a mean of the same episodes can differ between them in its last bit; each
keeps its own, so the tables and the rliable aggregates stay as published.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import polars as pl

from softarm.lake.query import scan
from softarm.lake.schema import CELL_KEYS
from softarm.metrics import (
    ACTION_MAGNITUDE,
    EPISODE_LENGTH,
    FINAL_DISTANCE,
    RUN_SCORES,
    SATURATION,
    SETTLING_TIME,
    Metric,
)
from softarm.stats import wilson_interval

SUMMARY_KEYS = (*CELL_KEYS, "deterministic")
"""Default grouping of :func:`summarize`: one evaluated cell, sampled or mean actions apart."""


def scores(episodes: pl.DataFrame, by: Sequence[str], metrics: Sequence[Metric] = RUN_SCORES) -> pl.DataFrame:
    """One row per group of ``by``, sorted by it: ``episodes`` and the mean of each of ``metrics``
    (default :data:`~softarm.metrics.RUN_SCORES`) whose column ``episodes`` has, named by the metric
    (``success_rate`` a rate, ``final_distance`` [m], ``episode_length`` [steps]). A mean is over the
    group's non-null values (a settle step over the episodes that settled; null where none did)."""
    keys = list(by)
    means = [pl.col(m.column).cast(pl.Float64).mean().alias(m.name) for m in metrics if m.column in episodes.columns]
    return episodes.group_by(keys).agg(pl.len().alias("episodes"), *means).sort(keys)


def unique_episodes(episodes: pl.DataFrame | pl.LazyFrame) -> pl.DataFrame | pl.LazyFrame:
    """``episodes`` with each episode once: one is identified by (cell, ``deterministic``,
    ``eval_seed``, ``episode``) and is the same row wherever it was computed, so rows repeated by
    overlapping evaluations (a learning-curve point and the final evaluation of one checkpoint)
    count once."""
    names = episodes.collect_schema().names()
    identity = [k for k in (*SUMMARY_KEYS, "eval_seed", "episode") if k in names]
    return episodes.unique(subset=identity, keep="first", maintain_order=True)


MEAN_SD = (FINAL_DISTANCE, EPISODE_LENGTH, ACTION_MAGNITUDE, SETTLING_TIME, SATURATION)
"""The metrics :func:`summarize` gives a mean and an sd of, in the order of its columns."""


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
        for metric in MEAN_SD:
            # A frame of episodes older than a column of ``EPISODES.added`` may lack it: all null.
            column = metric.column
            known = part[column].drop_nulls() if column in part.columns else pl.Series([], dtype=pl.Float64)
            values = known.cast(pl.Float64).to_numpy()
            row[f"{metric.name}_mean"] = float(values.mean()) if values.size else None
            row[f"{metric.name}_sd"] = float(values.std(ddof=1)) if values.size > 1 else None
        row["settled"] = part["settling_time"].count()
        row["unstable_rate"] = float(part["unstable"].mean())
        row["return_mean"] = float(part["return"].cast(pl.Float64).to_numpy().mean())
        rows.append(row)
    floats = {f"{m.name}_{s}": pl.Float64 for m in MEAN_SD for s in ("mean", "sd")}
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
        *floats,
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
