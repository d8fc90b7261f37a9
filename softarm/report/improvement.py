"""The episode-level comparison of two learners per (scenario, n): P(an episode of X beats one
of Y), the difference of their means in the metric's unit with a verdict, and the crossover n
(MAPPO vs PPO by default, the paper's question)."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCH_PAIRS
from softarm.metrics import FINAL_DISTANCE, SUCCESS_RATE, Metric
from softarm.report.data import seed_groups
from softarm.report.labels import POLICIES, SCENARIOS
from softarm.report.plotting import error_bars, save_figure
from softarm.report.render import markdown_table, write_csv
from softarm.stats import crossover_distribution, mean_difference, probability_of_improvement, within_tie

PAIR = ARCH_PAIRS[0]
"""The default (X, Y) of :func:`improvement`: does distributed MAPPO improve on centralised PPO."""
COMPARED = (FINAL_DISTANCE, SUCCESS_RATE)


def improvement_fields(x: str, y: str) -> tuple[str, ...]:
    """The CSV columns of :func:`improvement` for the pair (X, Y) (for the default pair, p_mappo_better)."""
    return (
        "scenario",
        "metric",
        "n",
        f"p_{x}_better",
        "ci_low",
        "ci_high",
        "difference",
        "difference_low",
        "difference_high",
        "unit",
        "verdict",
        f"episodes_{y}",
        f"episodes_{x}",
        f"seeds_{y}",
        f"seeds_{x}",
    )


def effect_verdict(metric: Metric, difference: float, low: float, high: float) -> str:
    """What the difference X - Y (in ``metric.unit``) says: ``X better``, ``Y better``, ``tie`` (a
    difference within the metric's tie, 1 pp of success, in floating point: :func:`within_tie`) or
    ``unresolved`` (its interval holds 0)."""
    if metric.tie and within_tie(difference, metric.tie * metric.scale):
        return "tie"
    if low <= 0.0 <= high:
        return "unresolved"
    better = difference > 0 if metric.higher_is_better else difference < 0
    return "X better" if better else "Y better"


def improvement(
    episodes: pl.DataFrame, n_boot: int = 1000, pair: tuple[str, str] = PAIR
) -> tuple[list[dict], list[dict]]:
    """Per (scenario, n), for ``pair`` = (X, Y), two learners of ``ARCHS``: the episode-level
    P(an episode of X ends closer than, or succeeds where, an episode of Y does; ties 1/2), the
    difference of the means X - Y in mm or percentage points with its verdict
    (:func:`effect_verdict`), and the crossover n.

    Intervals are two-level bootstraps (training seeds, then their episodes): with one training
    per cell they hold that training's episode spread only. The crossover is the smallest n from
    which P > 1/2 at every larger n; its uncertainty is the share of bootstrap draws per value.
    """
    x_arch, y_arch = pair
    rows, crossings = [], []
    for (scenario,), part in sorted(episodes.filter(pl.col("arch").is_in(pair)).group_by(["scenario"])):
        for metric in COMPARED:
            lower = not metric.higher_is_better
            ns, xs, ys = [], [], []
            for n in sorted(part["n"].unique().to_list()):
                x_part = part.filter((pl.col("n") == n) & (pl.col("arch") == x_arch))
                y_part = part.filter((pl.col("n") == n) & (pl.col("arch") == y_arch))
                if x_part.is_empty() or y_part.is_empty():
                    continue
                x, y = seed_groups(x_part, metric.column), seed_groups(y_part, metric.column)
                p, low, high = probability_of_improvement(x, y, lower_is_better=lower, n_boot=n_boot)
                diff, diff_low, diff_high = (metric.scale * v for v in mean_difference(x, y, n_boot=n_boot))
                rows.append(
                    {
                        "scenario": scenario,
                        "metric": metric.name,
                        "n": int(n),
                        f"p_{x_arch}_better": p,
                        "ci_low": low,
                        "ci_high": high,
                        "difference": diff,
                        "difference_low": diff_low,
                        "difference_high": diff_high,
                        "unit": metric.unit,
                        "verdict": effect_verdict(metric, diff, diff_low, diff_high),
                        f"episodes_{y_arch}": y_part.height,
                        f"episodes_{x_arch}": x_part.height,
                        f"seeds_{y_arch}": len(y),
                        f"seeds_{x_arch}": len(x),
                    }
                )
                ns.append(int(n)), xs.append(x), ys.append(y)
            if ns:
                point, dist = crossover_distribution(ns, xs, ys, lower_is_better=lower, n_boot=max(100, n_boot // 2))
                crossings.append(
                    {
                        "scenario": scenario,
                        "metric": metric.name,
                        "crossover_n": point,
                        "bootstrap": {("none" if k is None else str(k)): v for k, v in dist.items()},
                    }
                )
    return rows, crossings


def write_improvement(
    rows: list[dict], crossings: list[dict], out_stem: Path, pair: tuple[str, str] = PAIR
) -> list[Path]:
    """STEM.md (both tables), STEM.csv (the first) and STEM.json (the crossover distributions)."""
    x, y = pair
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    csv_path = write_csv(out_stem.with_suffix(".csv"), rows, improvement_fields(x, y))
    one_training = all(r[f"seeds_{x}"] == 1 and r[f"seeds_{y}"] == 1 for r in rows)
    spread = (
        "One training each: every interval holds the spread of these two trainings' episodes, not the "
        "spread between trainings, which is far larger (docs/results/precision.md)."
        if one_training
        else "Intervals: 95 %, two-level bootstrap (training seeds, then their episodes)."
    )
    tie = SUCCESS_RATE.tie * SUCCESS_RATE.scale
    lines = markdown_table(
        f"**Episode-level comparison of {POLICIES[x].description} (X) with {POLICIES[y].description} (Y).** "
        "P(X better): the probability that an episode of X ends closer to the target than an episode "
        "of Y (final distance), or succeeds where it fails (success), a tie counting 1/2: the "
        "Mann-Whitney statistic over all pairs of their episodes. Difference: mean of X - mean of Y, "
        f"in mm or percentage points; a success difference of at most {tie:g} pp is a tie, and "
        f"'unresolved' means its interval holds 0. {spread}",
        [
            "Scenario",
            "Metric",
            "n",
            f"P({POLICIES[x].short} better) [95 % CI]",
            "difference X - Y [95 % CI]",
            "verdict",
        ],
        [
            [
                r["scenario"],
                r["metric"],
                str(r["n"]),
                f"{r[f'p_{x}_better']:.3f} [{r['ci_low']:.3f}, {r['ci_high']:.3f}]",
                f"{r['difference']:+.2f} [{r['difference_low']:+.2f}, {r['difference_high']:+.2f}] {r['unit']}",
                r["verdict"],
            ]
            for r in rows
        ],
    )
    lines.append("")
    lines += markdown_table(
        f"**Crossover n** (smallest n from which {POLICIES[x].short} wins, P > 1/2, at every larger n; "
        "share of bootstrap draws per value).",
        ["Scenario", "Metric", "Crossover n", "Bootstrap distribution"],
        [
            [
                c["scenario"],
                c["metric"],
                "none" if c["crossover_n"] is None else str(c["crossover_n"]),
                ", ".join(f"{k}: {v:.2f}" for k, v in sorted(c["bootstrap"].items(), key=lambda kv: -kv[1])),
            ]
            for c in crossings
        ],
    )
    md = write_text(out_stem.with_suffix(".md"), "\n".join(lines) + "\n")
    json_path = write_text(out_stem.with_suffix(".json"), json.dumps(crossings, indent=2) + "\n")
    return [md, csv_path, json_path]


def improvement_figure(rows: list[dict], out: Path, pair: tuple[str, str] = PAIR) -> Path:
    """P(X improves on Y) vs n per scenario for ``pair`` = (X, Y), with 95 % bootstrap CIs."""
    x_arch, y_arch = pair
    fig, axes = plt.subplots(1, len(COMPARED), figsize=(10, 3.8), squeeze=False, sharey=True)
    for i, metric in enumerate(COMPARED):
        ax = axes[0, i]
        for scenario in SCENARIOS.values():
            cell = sorted(
                (r for r in rows if r["scenario"] == scenario.name and r["metric"] == metric.name),
                key=lambda r: r["n"],
            )
            if not cell:
                continue
            x = np.array([r["n"] for r in cell])
            p = np.array([r[f"p_{x_arch}_better"] for r in cell])
            err = error_bars(p, [r["ci_low"] for r in cell], [r["ci_high"] for r in cell])
            ax.errorbar(x, p, yerr=err, marker="o", capsize=3, label=scenario.label)
        ax.axhline(0.5, color="k", lw=0.8, ls=":")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("sections n")
        ax.set_title(metric.label)
    axes[0, 0].set_ylabel(f"P({POLICIES[x_arch].short} better than {POLICIES[y_arch].short})")
    axes[0, 0].legend(fontsize=8)
    return save_figure(fig, out)
