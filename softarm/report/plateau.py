"""Still learning at the budget? The change of each training's checkpoint scores over its last third.

Per training (arch, n, seed) of the nominal curves, the *reference* checkpoint is its last evaluated
one at or before :data:`LATE_FRACTION` of its final update; the change is the final checkpoint's
score minus the reference's, of success (percentage points) and final distance (mm). Per (arch, n),
the mean change over trainings with a 95 % percentile-bootstrap interval over them
(:func:`softarm.stats.run_mean_ci`): a success change whose interval lies above 0 reads *rising*,
below 0 *falling*, otherwise *flat*; one training prints no interval and no trend (it has no spread
between trainings). A training whose only checkpoint past the reference is the reference itself
(no evaluated checkpoint at or before the fraction) is left out and counted as such.
"""

from __future__ import annotations

from fractions import Fraction

import polars as pl

from softarm.config import ARCHS
from softarm.report.render import interval, markdown_table
from softarm.stats import run_mean_ci

LATE_FRACTION = Fraction(2, 3)
"""The reference checkpoint is the last one at or before this fraction of the final update."""
FIELDS = (
    "arch",
    "n",
    "trainings",
    "from_update",
    "to_update",
    "success_change_pp",
    "success_low",
    "success_high",
    "distance_change_mm",
    "distance_low",
    "distance_high",
    "trend",
)


def late_change(scores: pl.DataFrame, fraction: float = float(LATE_FRACTION)) -> pl.DataFrame:
    """Per training (arch, n, seed) with a reference checkpoint: ``from_update`` (the reference),
    ``to_update`` (the final), ``success_change_pp`` and ``distance_change_mm``, final minus reference.

    ``scores``: one row per evaluated checkpoint (arch, n, seed, update) with ``success_rate`` (a
    fraction) and ``final_distance`` (m), as :func:`softarm.report.sample_efficiency.checkpoint_scores`.
    """
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction must be in (0, 1), got {fraction}")
    keys = ["arch", "n", "seed"]
    final = scores.sort("update").group_by(keys).last()
    bound = final.select(*keys, (pl.col("update") * fraction).alias("bound"), pl.col("update").alias("to_update"))
    reference = (
        scores.join(bound, on=keys)
        .filter(pl.col("update") <= pl.col("bound"))
        .sort("update")
        .group_by(keys)
        .last()
        .select(*keys, pl.col("update").alias("from_update"), "success_rate", "final_distance")
    )
    return (
        final.join(reference, on=keys, suffix="_reference")
        .select(
            *keys,
            "from_update",
            pl.col("update").alias("to_update"),
            (100.0 * (pl.col("success_rate") - pl.col("success_rate_reference"))).alias("success_change_pp"),
            (1000.0 * (pl.col("final_distance") - pl.col("final_distance_reference"))).alias("distance_change_mm"),
        )
        .sort(keys)
    )


def trend(low: float | None, high: float | None) -> str:
    """``rising`` / ``falling`` where the success change's interval excludes 0; ``flat`` where it
    holds 0; ``one training`` where there is no interval."""
    if low is None or high is None:
        return "one training"
    return "rising" if low > 0 else "falling" if high < 0 else "flat"


def plateau_table(changes: pl.DataFrame, trainings: pl.DataFrame, n_boot: int, seed: int = 0) -> list[dict]:
    """Per (arch, n) of ``trainings`` (one row per training: arch, n, seed): the mean changes of
    :func:`late_change` over its trainings with their intervals, the updates compared and the trend."""
    rows = []
    cells = sorted(trainings.group_by(["arch", "n"]).len().iter_rows(), key=lambda r: (ARCHS.index(r[0]), r[1]))
    for arch, n, total in cells:
        part = changes.filter((pl.col("arch") == arch) & (pl.col("n") == n))
        row = {"arch": arch, "n": int(n), "trainings": part.height, "left_out": int(total) - part.height}
        if part.is_empty():
            rows.append({**row, **dict.fromkeys(FIELDS[3:])})
            continue
        success, s_low, s_high = run_mean_ci(part["success_change_pp"].to_numpy(), n_boot, seed=seed)
        distance, d_low, d_high = run_mean_ci(part["distance_change_mm"].to_numpy(), n_boot, seed=seed)
        rows.append(
            {
                **row,
                "from_update": int(part["from_update"].min()),
                "to_update": int(part["to_update"].max()),
                "success_change_pp": success,
                "success_low": s_low,
                "success_high": s_high,
                "distance_change_mm": distance,
                "distance_low": d_low,
                "distance_high": d_high,
                "trend": trend(s_low, s_high),
            }
        )
    return rows


def plateau_markdown(rows: list[dict]) -> str:
    """The table of :func:`plateau_table` rows, its statistic defined in the caption."""

    def cell(value: float | None, low: float | None, high: float | None) -> str:
        if value is None:
            return "-"
        return f"{value:+.1f}" + interval(low, high, lambda v: f"{v:+.1f}")

    left_out = sum(r["left_out"] for r in rows)
    caption = (
        "**Still learning at the budget?** Per training, the change of its checkpoint success "
        "(percentage points) and final distance (mm) from its last evaluated checkpoint at or before "
        f"{LATE_FRACTION} of its final update to its final checkpoint (nominal curves); the mean "
        "over trainings [95 % percentile-bootstrap CI over them]. Success *rising* / *falling*: its "
        "interval lies above / below 0; *flat* otherwise; no correction for the number of cells; one "
        "training prints no interval and no trend."
        + (f" {left_out} training(s) with no checkpoint that early are left out." if left_out else "")
    )
    lines = markdown_table(
        caption,
        ["arch", "n", "trainings", "updates", "success change (pp)", "final distance change (mm)", "success"],
        [
            [
                r["arch"],
                str(r["n"]),
                str(r["trainings"]),
                "-" if r["from_update"] is None else f"{r['from_update']} -> {r['to_update']}",
                cell(r["success_change_pp"], r["success_low"], r["success_high"]),
                cell(r["distance_change_mm"], r["distance_low"], r["distance_high"]),
                r["trend"] or "-",
            ]
            for r in rows
        ],
    )
    return "\n".join(lines) + "\n"
