"""The local-observability study's table, CSV and figure: :mod:`softarm.report.observability`
computes the family's rows, this module renders them (the Markdown table with its caption, the CSV
of every row, the figure of X - Y per n and pooled) and writes them."""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.report.observability import (
    ALPHA,
    METRICS,
    PERMUTATIONS,
    SETTINGS,
    UNRESOLVED,
    metric_of,
    observability,
    run_scores,
)
from softarm.report.plotting import error_bars, save_figure
from softarm.report.render import interval, markdown_table, write_csv
from softarm.significance import FEW_RUNS

FIELDS = (
    "comparison",
    "question",
    "x",
    "y",
    "metric",
    "unit",
    "n",
    "runs_x",
    "runs_y",
    "difference",
    "difference_low",
    "difference_high",
    "p_x_better",
    "p_x_better_low",
    "p_x_better_high",
    "p",
    "p_floor",
    "p_holm",
    "verdict",
    "labellings",
    "exact",
)


def caption(permutations: int, n_boot: int, seed: int, tests: int) -> str:
    return (
        "**Local observability: X vs Y over training runs.** A run is one training (setting, arch, "
        "n, seed), scored in each scenario by the mean over its final evaluation episodes. Per n: "
        "*X - Y* is the mean over the scenarios of (mean of X's runs - mean of Y's runs), in "
        "percentage points (success) or mm (final distance, negative: X nearer the target), with a "
        f"95 % bootstrap CI over runs ({n_boot} draws, whole trainings resampled, each with its "
        "scenario scores); *P(X better)* is rliable's probability of improvement, the share of pairs (a run "
        "of X, a run of Y) in which X's run is better (higher success, lower distance; success rates "
        "within 1 pp count 1/2), averaged over the scenarios, with its CI. These are effect sizes; "
        "the test is the *pooled* row: *X - Y* the mean over n of the per-n differences (CI resampling "
        "whole trainings within each n), *P(X better)* the mean over n; *p* the two-sided permutation "
        "test of the training labels stratified by n (within each n the trainings of X and Y are "
        "relabelled, each training's scenario scores kept together; statistic the pooled X - Y; "
        f"{permutations} Monte Carlo relabellings, seed {seed}, p = (1 + #{{|T*| >= |T|}}) / (1 + N), "
        "or every relabelling where they are fewer); *Holm p* is Holm's step-down adjustment of p "
        f"over the {tests} tests of the family (every comparison x metric run); *verdict*: X better "
        f"or worse where Holm p <= {ALPHA}, else {UNRESOLVED}."
    )


def observability_markdown(
    rows: list[dict],
    skipped: list[dict],
    lakes: dict[str, str],
    permutations: int,
    n_boot: int,
    seed: int,
) -> str:
    tests = sum(r["n"] == "pooled" for r in rows)
    body = []
    for r in rows:
        metric = metric_of(r)
        fmt = functools.partial(lambda m, v: f"{v:+.{m.unit_decimals}f}", metric)
        diff = fmt(r["difference"]) + interval(r["difference_low"], r["difference_high"], fmt) + f" {metric.unit}"
        p_better = f"{r['p_x_better']:.2f}" + interval(r["p_x_better_low"], r["p_x_better_high"], lambda v: f"{v:.2f}")
        pooled = r["n"] == "pooled"
        n = f"pooled ({r['pooled_n']})" if pooled else r["n"]
        test = [f"{r['p']:.4f}", f"{r['p_holm']:.4f}", r["verdict"]] if pooled else ["", "", ""]
        if not pooled and r.get("p") is not None:  # few runs a side: the interval alone misleads
            test[0] = f"{r['p']:.4f} (smallest {r['p_floor']:.4f})"
            diff += " (unreliable)"
        cells = [r["comparison"], r["question"], metric.short, n, f"{r['runs_x']}, {r['runs_y']}"]
        body.append([*cells, diff, p_better, *test])
    header = ["X vs Y", "question", "metric", "n", "runs X, Y", "X - Y [95 % CI]", "P(X better) [95 % CI]"]
    lines = markdown_table(caption(permutations, n_boot, seed, tests), [*header, "p", "Holm p", "verdict"], body)
    lines += unreachable(rows)
    if any(r["n"] != "pooled" and r.get("p") is not None for r in rows):
        lines += ["", FEW_RUNS_NOTE]
    lines += [
        "",
        "Settings: " + "; ".join(f"**{label}** {SETTINGS[label]} (`{lake}`)" for label, lake in lakes.items()),
    ]
    if skipped:
        lines += ["", "Not run (their settings or archs are not among the inputs):", ""]
        lines += [f"- {s['comparison']} ({s['question']}): {s['reason']}" for s in skipped]
    return "\n".join(lines) + "\n"


FEW_RUNS_NOTE = (
    f"**{FEW_RUNS} or fewer runs a side:** a per-n interval over so few trainings is *unreliable* (it "
    "resamples a handful of values and comes out too narrow); such a row gives, in *p*, that n's own "
    "two-sided permutation p of the training labels and the smallest p its run counts allow (0.1000 "
    "for 3 against 3), outside Holm's correction."
)


def unreachable(rows: list[dict]) -> list[str]:
    """A paragraph when no verdict can be reached, whatever the scores: Holm's smallest adjusted p
    is the number of tests times the smallest p any test's strata sizes allow (too few trainings)."""
    tests = [r for r in rows if r["n"] == "pooled"]
    floor = min((r["p_floor"] for r in tests), default=0.0)
    if len(tests) * floor <= ALPHA:
        return []
    return [
        "",
        f"**No verdict can be reached with these trainings:** the smallest p a test here can give is "
        f"{floor:.4f}, whatever the scores, and Holm multiplies the smallest p by the {len(tests)} tests, "
        f'so no adjusted p can be below {min(1.0, len(tests) * floor):.3f} > {ALPHA}. "{UNRESOLVED}" then '
        "says nothing about equality: read the differences and P(X better) with their CIs.",
    ]


def figure(rows: list[dict], out: Path) -> Path:
    """One panel per metric: X - Y in its unit per n (and pooled), each comparison a series with
    its 95 % CI; filled markers where the pooled test survives Holm."""
    comparisons = list(dict.fromkeys(r["comparison"] for r in rows))
    ns = sorted({int(r["n"]) for r in rows if r["n"] != "pooled"})
    positions = {str(n): i for i, n in enumerate(ns)} | {"pooled": len(ns) + 0.5}
    fig, axes = plt.subplots(1, len(METRICS), figsize=(7 * len(METRICS), 5), squeeze=False)
    palette = plt.get_cmap("tab20")
    width = 0.7 / max(len(comparisons), 1)
    for ax, metric in zip(axes[0], METRICS):
        for i, name in enumerate(comparisons):
            cell = [r for r in rows if r["comparison"] == name and r["metric"] == metric.name]
            if not cell:
                continue
            shown = any(r.get("verdict", UNRESOLVED) != UNRESOLVED for r in cell)
            x = np.array([positions[r["n"]] for r in cell]) + width * (i - (len(comparisons) - 1) / 2)
            est = [r["difference"] for r in cell]
            low = [np.nan if r["difference_low"] is None else r["difference_low"] for r in cell]
            high = [np.nan if r["difference_high"] is None else r["difference_high"] for r in cell]
            colour = palette(i % 20)
            ax.errorbar(
                x,
                est,
                yerr=error_bars(est, low, high),
                capsize=2,
                marker="o",
                ls="none",
                color=colour,
                mfc=colour if shown else "white",
                label=name,
            )
        ax.axhline(0.0, color="k", lw=0.8, ls=":")
        ax.set_xticks(list(positions.values()), [*map(str, ns), "pooled"])
        ax.set_xlabel("sections n")
        ax.set_ylabel(f"X - Y, {metric.short} ({metric.unit})")
    axes[0, -1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(f"Local observability: X - Y over runs (95 % CIs); filled: Holm-adjusted p <= {ALPHA}")
    return save_figure(fig, out)


def write_observability(
    episodes: dict[str, pl.DataFrame],
    lakes: dict[str, str],
    out_stem: Path,
    figure_path: Path,
    n_boot: int = 1000,
    permutations: int = PERMUTATIONS,
    seed: int = 0,
) -> list[Path]:
    """STEM.md, STEM.csv and the figure of :func:`observability` over the final ``episodes`` of each
    setting (label -> frame; ``lakes``: label -> where it was read, for the table's note)."""
    rows, skipped = observability(run_scores(episodes), n_boot, permutations, seed)
    if not rows:
        raise ValueError(
            f"no comparison of the family can be run from the settings {', '.join(episodes)}: "
            + "; ".join(f"{s['comparison']}: {s['reason']}" for s in skipped)
        )
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    return [
        write_text(
            out_stem.with_suffix(".md"), observability_markdown(rows, skipped, lakes, permutations, n_boot, seed)
        ),
        write_csv(out_stem.with_suffix(".csv"), rows, FIELDS),
        figure(rows, figure_path),
    ]
