"""Sample efficiency: checkpoint success against env steps, and the env steps to reach a level.

The curves lake holds the nominal evaluation of every evaluated checkpoint (``curve_episodes``
each, every ``curve_every`` updates); the training lake gives each update's cumulative env
steps, so every architecture is compared at the same number of samples. A training that never
reaches the level is *censored* at its budget: it enters the statistics as "not before the
budget" (infinity), never as the budget itself, so a median or a CI bound past the budget reads
as such instead of as a number that was not measured. Which architecture learns faster is
:func:`sooner`: the chance that a training of one reaches the level before a training of the
other at the same n, pooled over n.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCH_PAIRS, ARCHS
from softarm.lake.summary import scores
from softarm.report.labels import POLICIES
from softarm.report.plateau import late_change, plateau_markdown, plateau_table
from softarm.report.plotting import save_figure, seed_band, seed_band_note, seeds_per_cell
from softarm.report.render import markdown_table, write_csv

KEYS = ["arch", "n", "seed", "update"]


def checkpoint_scores(curves: pl.DataFrame, training: pl.DataFrame) -> pl.DataFrame:
    """One row per evaluated checkpoint (arch, n, seed, update) of the nominal scenario: its
    :func:`softarm.lake.summary.scores`, and the env steps the training had taken by then."""
    learned = curves.filter((pl.col("scenario") == "nominal") & pl.col("arch").is_in(ARCHS))
    steps = training.select([*KEYS, "env_steps"])
    joined = scores(learned, by=KEYS).join(steps, on=KEYS, how="left").sort(KEYS)
    missing = joined.filter(pl.col("env_steps").is_null())
    if missing.height:
        first = missing.row(0, named=True)
        raise ValueError(
            f"the training lake has no update {first['update']} of {first['arch']} n={first['n']} "
            f"seed={first['seed']}, which the curves evaluated"
        )
    return joined


def steps_to_level(scores: pl.DataFrame, level: float) -> pl.DataFrame:
    """Per training (arch, n, seed): the env steps of its first checkpoint with success >= ``level``
    (null when none: censored), and the env steps of its last evaluated checkpoint."""
    return (
        scores.group_by(["arch", "n", "seed"])
        .agg(
            pl.col("env_steps").filter(pl.col("success_rate") >= level).min().alias("steps_to_level"),
            pl.col("env_steps").max().alias("budget_steps"),
        )
        .sort(["arch", "n", "seed"])
    )


def median_with_ci(values: np.ndarray, n_boot: int, seed: int) -> tuple[float, float, float]:
    """Median of ``values`` (inf = censored) and a 95 % percentile-bootstrap CI over them.

    The bounds take order statistics (no interpolation), so a bound is a measured value or inf.
    """
    rng = np.random.default_rng(seed)
    draws = np.quantile(
        rng.choice(values, size=(n_boot, values.size), replace=True), 0.5, axis=1, method="inverted_cdf"
    )
    median = float(np.quantile(values, 0.5, method="inverted_cdf"))
    low = float(np.quantile(np.sort(draws), 0.025, method="lower"))
    high = float(np.quantile(np.sort(draws), 0.975, method="higher"))
    return median, low, high


def level_table(per_seed: pl.DataFrame, level: float, n_boot: int, seed: int = 0) -> list[dict]:
    """Per (arch, n): trainings, how many reached ``level``, the median env steps to it [95 % CI]."""
    rows = []
    for (arch, n), part in sorted(per_seed.group_by(["arch", "n"]), key=lambda kv: (ARCHS.index(kv[0][0]), kv[0][1])):
        values = part["steps_to_level"].cast(pl.Float64).fill_null(math.inf).to_numpy()
        median, low, high = median_with_ci(values, n_boot, seed)
        rows.append(
            {
                "arch": arch,
                "n": int(n),
                "level": level,
                "seeds": int(values.size),
                "reached": int(np.isfinite(values).sum()),
                "median_steps": median,
                "ci_low": low,
                "ci_high": high,
                "budget_steps": int(part["budget_steps"].max()),
            }
        )
    return rows


def sooner(per_seed: pl.DataFrame, x: str, y: str, n_boot: int, seed: int = 0) -> dict:
    """P(a training of ``x`` reaches the level in fewer env steps than one of ``y`` at the same n),
    averaged over the n both have, and its 95 % stratified-bootstrap CI (seeds resampled within
    each (arch, n)). A tie, the same checkpoint or neither reaching the level, counts 1/2, so
    P(x sooner) + P(y sooner) = 1.
    """
    rng = np.random.default_rng(seed)
    ns = sorted(set(per_seed.filter(pl.col("arch") == x)["n"]) & set(per_seed.filter(pl.col("arch") == y)["n"]))
    if not ns:
        raise ValueError(f"no n has trainings of both {x} and {y}")
    point, draws = [], []
    for n in ns:
        xs, ys = (
            per_seed.filter((pl.col("arch") == arch) & (pl.col("n") == n))["steps_to_level"]
            .cast(pl.Float64)
            .fill_null(math.inf)
            .to_numpy()
            for arch in (x, y)
        )
        point.append(_p_sooner(xs[None, :], ys[None, :])[0])
        draws.append(_p_sooner(rng.choice(xs, (n_boot, xs.size)), rng.choice(ys, (n_boot, ys.size))))
    pooled = np.mean(draws, axis=0)
    return {
        "x": x,
        "y": y,
        "p_x_sooner": float(np.mean(point)),
        "ci_low": float(np.quantile(pooled, 0.025)),
        "ci_high": float(np.quantile(pooled, 0.975)),
        "ns": len(ns),
    }


def _p_sooner(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Per row b: the share of pairs (i, j) with xs[b, i] < ys[b, j], ties 1/2. xs: (B, I), ys: (B, J)."""
    a, b = xs[:, :, None], ys[:, None, :]
    return ((a < b) + 0.5 * (a == b)).mean(axis=(1, 2))


def sooner_markdown(
    rows: list[dict],
    level: float,
    one_training: bool = False,
    lakes: tuple[str, str] | None = None,
    min_seeds: int = 0,
) -> str:
    """The table of :func:`sooner` rows: P(X sooner) between archs of one lake; or, given ``lakes``
    = (base, other), between the two lakes per arch (:func:`softarm.report.compare.compare_sooner`
    rows, X the other lake), on the seeds both share at the n with ``min_seeds`` or more of them."""
    percent = f"{100 * level:.0f} %"
    if lakes:
        base, other = lakes
        lines = markdown_table(
            f"**Sample efficiency, {base} vs {other}** (nominal curves). P({other} sooner): the chance that a "
            f"training of {other} reaches {percent} success in fewer env steps than one of {base} at the same n "
            "(ties, the same checkpoint or neither reaching it, 1/2), pooled over n, [95 % stratified-bootstrap "
            f"CI over seeds]; only seeds of both lakes, and n with at least {min_seeds} of them.",
            ["arch", f"P({other} sooner) [95 % CI]", "n (seeds)"],
            [
                [
                    r["arch"],
                    f"{r['p_x_sooner']:.2f} [{r['ci_low']:.2f}, {r['ci_high']:.2f}]",
                    ", ".join(f"{n} ({k})" for n, k in r["seeds_per_n"].items()),
                ]
                for r in rows
            ],
        )
        return "\n".join(lines) + "\n"
    spread = (
        "One training per cell: P is the share of n at which X's training got there first, and no "
        "interval is printed (one training has no spread between trainings)."
        if one_training
        else "[95 % stratified-bootstrap CI, seeds resampled within each n]."
    )
    lines = markdown_table(
        f"**Which learns faster per sample.** P(X reaches {percent} in fewer env steps than Y): "
        "over every pair of an X and a Y training at the same n (a tie, the same checkpoint or neither "
        f"reaching it, counts 1/2), averaged over n. {spread}",
        ["X", "Y", "P(X sooner)", "n"],
        [
            [
                r["x"],
                r["y"],
                f"{r['p_x_sooner']:.2f}" + ("" if one_training else f" [{r['ci_low']:.2f}, {r['ci_high']:.2f}]"),
                str(r["ns"]),
            ]
            for r in rows
        ],
    )
    return "\n".join(lines) + "\n"


FIELDS = ("arch", "n", "level", "seeds", "reached", "median_steps", "ci_low", "ci_high", "budget_steps")


def _steps_text(value: float, budget: int) -> str:
    return f"> {budget / 1e6:.2f} M (censored)" if math.isinf(value) else f"{value / 1e6:.2f} M"


def level_markdown(rows: list[dict]) -> str:
    level = rows[0]["level"] if rows else 0.9
    one_training = bool(rows) and all(r["seeds"] == 1 for r in rows)
    spread = (
        "One training per cell: its env steps, with no interval (one training has no spread between trainings)."
        if one_training
        else "Median over training seeds, [95 % bootstrap CI over seeds]."
    )
    lines = [
        f"**Env steps to {100 * level:.0f} % success** (nominal; a checkpoint's success over its curve "
        f"episodes). {spread} A training that never reached the level counts as censored at its budget.",
        "",
        "| arch | n | seeds | reached | " + ("env steps |" if one_training else "median env steps | 95 % CI |"),
        "|---|---|---|---|---|" + ("" if one_training else "---|"),
    ]
    for r in rows:
        budget = r["budget_steps"]
        cells = f"| {r['arch']} | {r['n']} | {r['seeds']} | {r['reached']} | {_steps_text(r['median_steps'], budget)} |"
        if not one_training:
            cells += f" [{_steps_text(r['ci_low'], budget)}, {_steps_text(r['ci_high'], budget)}] |"
        lines.append(cells)
    return "\n".join(lines) + "\n"


def write_sample_efficiency(
    curves: pl.DataFrame, training: pl.DataFrame, out_stem: Path, figure: Path, level: float, n_boot: int
) -> list[Path]:
    """STEM.md (env steps to ``level`` per (arch, n), :func:`sooner` for each pair of
    ``ARCH_PAIRS`` in the lake, then whether each cell still learns at the budget:
    :mod:`softarm.report.plateau`), STEM.csv (the first table) and the curves figure."""
    if not 0.0 < level <= 1.0:
        raise ValueError(f"--level must be in (0, 1], got {level}")
    scores = checkpoint_scores(curves, training)
    if scores.is_empty():
        raise ValueError("the curves lake holds no nominal learner evaluations")
    per_seed = steps_to_level(scores, level)
    rows = level_table(per_seed, level, n_boot)
    archs = set(per_seed["arch"])
    pairs = [sooner(per_seed, x, y, n_boot) for x, y in ARCH_PAIRS if {x, y} <= archs]
    md, csv_path = out_stem.with_suffix(".md"), out_stem.with_suffix(".csv")
    one_training = per_seed.group_by(["arch", "n"]).len()["len"].max() == 1
    plateau = plateau_markdown(plateau_table(late_change(scores), per_seed, n_boot))
    sooner_part = "\n" + sooner_markdown(pairs, level, one_training) if pairs else ""
    write_text(md, level_markdown(rows) + sooner_part + "\n" + plateau)
    write_csv(csv_path, rows, FIELDS)
    return [md, csv_path, sample_efficiency_figure(scores, level, figure)]


def sample_efficiency_figure(scores: pl.DataFrame, level: float, out: Path) -> Path:
    """Checkpoint success and final distance against env steps, per n (columns) and arch, the
    mean over training seeds with a 95 % bootstrap band over them in cells of two or more seeds
    (the title says which). A row shares its y-axis."""
    ns = sorted(set(scores["n"].to_list()))
    seeds = seeds_per_cell(scores)
    fig, axes = plt.subplots(2, len(ns), figsize=(3.2 * len(ns), 6), squeeze=False, sharex="col", sharey="row")
    for j, n in enumerate(ns):
        for arch in ARCHS:
            cell = scores.filter((pl.col("n") == n) & (pl.col("arch") == arch))
            if cell.is_empty():
                continue
            colour = POLICIES[arch].colour
            for i, (column, scale) in enumerate((("success_rate", 100.0), ("final_distance", 1.0))):
                x, m, lo, hi = seed_band(cell, column, by="env_steps")
                axes[i, j].plot(x / 1e6, scale * m, "o-", ms=2.5, color=colour, label=POLICIES[arch].legend)
                if seeds[(arch, n)] >= 2:  # one seed has no spread between trainings to draw
                    axes[i, j].fill_between(x / 1e6, scale * lo, scale * hi, color=colour, alpha=0.2)
        axes[0, j].axhline(100 * level, color="0.6", linestyle=":", linewidth=1)
        axes[0, j].set_title(f"n = {n}")
        axes[1, j].set_xlabel("env steps (millions)")
    axes[0, 0].set_ylim(-3, 103)  # shared by the row: a rate in %
    axes[0, 0].set_ylabel("checkpoint success (%)")
    axes[1, 0].set_ylabel("final distance (m)")
    axes[0, 0].legend(fontsize=8)
    note = seed_band_note(seeds.values())
    fig.suptitle(f"Sample efficiency, nominal (dotted: {100 * level:.0f} %; {note})")
    return save_figure(fig, out)
