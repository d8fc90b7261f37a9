"""What every figure of the report shares: how a PNG is saved, error bars and bands over training
seeds, and the scripted controller's reference line."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import atomic_write
from softarm.lake.summary import scores
from softarm.report.labels import POLICIES, REFERENCE, REFERENCE_LABEL
from softarm.stats import bootstrap_ci


def save_figure(fig: plt.Figure, out: Path) -> Path:
    """Writes ``fig`` to ``out`` as a PNG (atomically) and closes it."""
    out = atomic_write(out, lambda handle: fig.savefig(handle, format="png", dpi=120, bbox_inches="tight"))
    plt.close(fig)
    return out


def error_bars(estimate, low, high) -> np.ndarray:
    """matplotlib's ``yerr`` (2, N) of intervals [low, high] around ``estimate``, clamped at zero.

    Every interval here contains its estimate, but computed in floats a bound can sit an ulp on the
    wrong side of it, and matplotlib rejects a negative error bar (NaN, an absent point, passes).
    """
    estimate, low, high = (np.asarray(v, dtype=np.float64) for v in (estimate, low, high))
    with np.errstate(invalid="ignore"):
        return np.maximum(np.stack([estimate - low, high - estimate]), 0.0)


def row_bars(cell: list[dict]) -> np.ndarray:
    """:func:`error_bars` (2, N) of table rows with ``mean``, ``ci_low`` and ``ci_high``."""
    return error_bars([r["mean"] for r in cell], [r["ci_low"] for r in cell], [r["ci_high"] for r in cell])


def seed_band(
    frame: pl.DataFrame, column: str, by: str = "update"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per value of ``by``: mean over seeds and a 95 % bootstrap band over seeds (the mean itself
    for one seed), as four arrays (values of ``by``, mean, low, high) of shape (N,)."""
    rows = []
    for (update,), part in sorted(frame.group_by([by]), key=lambda kv: kv[0]):
        values = part[column].drop_nulls().cast(pl.Float64).to_numpy()
        if values.size == 1:  # one seed: no band to draw, and 10,000 updates would pay for 10,000 bootstraps
            rows.append((update, values[0], values[0], values[0]))
        elif values.size:
            rows.append((update, *bootstrap_ci([values[i : i + 1] for i in range(values.size)], n_boot=200)))
    updates, means, lows, highs = np.array(rows, dtype=np.float64).reshape(-1, 4).T
    return updates, means, lows, highs


def seeds_per_cell(frame: pl.DataFrame, keys: tuple[str, ...] = ("arch", "n")) -> dict[tuple, int]:
    """Training seeds of each cell of ``frame`` (a band over seeds needs two or more)."""
    if frame.is_empty():
        return {}
    counts = frame.group_by(list(keys)).agg(pl.col("seed").n_unique().alias("_seeds"))
    return {tuple(row[k] for k in keys): row["_seeds"] for row in counts.iter_rows(named=True)}


def seed_band_note(counts) -> str:
    """What a figure's title says of its bands over seeds, from its cells' seed counts."""
    counts = sorted(set(counts))
    if not counts or counts[-1] < 2:
        return "one training per cell: no band between trainings"
    if counts[0] == counts[-1]:
        return f"bands: 95 % CI over {counts[0]} seeds"
    many = [c for c in counts if c >= 2]
    spread = f"{many[0]} seeds" if many[0] == many[-1] else f"{many[0]}-{many[-1]} seeds"
    if counts[0] < 2:
        return f"bands: 95 % CI over {spread}; none where a cell has one training"
    return f"bands: 95 % CI over {spread}"


def scripted_success(episodes: pl.DataFrame | None, scenario: str = "nominal") -> dict[int, float]:
    """Success (%) of the scripted controller per n in ``scenario`` (its final episodes; empty
    when ``episodes`` is None or holds none): the reference line of the figures that rank learners."""
    if episodes is None or episodes.is_empty():
        return {}
    part = episodes.filter((pl.col("arch") == REFERENCE) & (pl.col("scenario") == scenario))
    rates = scores(part, by=("n",))
    return {int(n): 100.0 * float(rate) for n, rate in zip(rates["n"], rates["success_rate"])}


def scripted_reference(episodes: pl.DataFrame | None) -> dict[tuple[str, int], float]:
    """(scenario, n) -> the scripted controller's success (%) in its final episodes (empty when
    the episodes hold no scripted ones)."""
    if episodes is None or episodes.is_empty():
        return {}
    return {
        (scenario, n): value
        for scenario in sorted(set(episodes["scenario"].to_list()))
        for n, value in scripted_success(episodes, scenario).items()
    }


def reference_line(ax, y: float, x0: float | None = None, x1: float | None = None, label: bool = True) -> None:
    """The scripted controller's value as a dashed line across ``ax`` (or from x0 to x1)."""
    style = {"color": POLICIES[REFERENCE].colour, "linestyle": "--", "linewidth": 1.2, "zorder": 1}
    name = REFERENCE_LABEL if label else "_nolegend_"
    if x0 is None:
        ax.axhline(y, label=name, **style)
    else:
        ax.plot([x0, x1], [y, y], label=name, **style)
