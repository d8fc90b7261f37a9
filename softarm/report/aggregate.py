"""Aggregate statistics over training runs, with rliable (Agarwal et al. 2021).

A *run* is one training (arch, n, seed) evaluated in one scenario; its score is its final
checkpoint's success rate or mean final distance over the cell's episodes. The *tasks* are
the n of the grid, so a score matrix is [seeds, n] per (scenario, arch). rliable gives:

- the interquartile mean (IQM) and the mean over runs x tasks, with stratified-bootstrap 95 %
  CIs (runs resampled within each task);
- the probability of improvement P(X > Y) of one architecture over another (Mann-Whitney per
  task, averaged over tasks), with its CI;
- performance profiles: the fraction of runs x tasks whose score beats tau, with bands;
- beside each P(X > Y), the effect size: the difference of means over runs in the metric's unit
  (percentage points, mm, steps), with its stratified-bootstrap CI over runs.

The scripted controller (no training: one exact run per n) is the reference every learner is
ranked against. With one training per cell no interval is printed: a bootstrap over one run
has no spread between trainings to show, and the table says so instead.

rliable assumes that higher is better; the final distance and the episode length enter negated
and leave in their units.
Per-n comparisons on episodes (the tables' CIs, ``softarm.stats``' two-level bootstrap over seeds
and episodes) stay where they are: rliable works on one score per run and has no episode level.

rliable draws its bootstrap indices from numpy's global generator, whatever ``random_state`` it
is given; every call here runs under :func:`_global_seed`, so the tables are reproducible and
the caller's generator is left as it was.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCH_PAIRS, ARCHS
from softarm.stats import run_mean_difference, run_probability_of_improvement

REFERENCE = "scripted"
"""The controller every learner is ranked against: it needs no training, so it has one run per n."""
METRICS = {
    "success_rate": ("success", 1.0),
    "final_distance": ("final_distance", -1.0),
    "episode_length": ("episode_length", -1.0),
}
"""Score name -> (episode column, sign that makes higher better)."""
PROFILE_METRICS = ("success_rate", "final_distance")
"""The metrics with performance profiles."""
TIES = {"success_rate": 0.01}
"""Run scores closer than this count as ties in P(X > Y): success rates within 1 percentage point."""
UNITS = {"success_rate": ("pp", 100.0), "final_distance": ("mm", 1000.0), "episode_length": ("steps", 1.0)}
"""Each score's difference unit and its factor from the score's own unit (a rate, metres, steps)."""


@contextlib.contextmanager
def _global_seed(seed: int) -> Iterator[None]:
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def run_scores(episodes: pl.DataFrame) -> pl.DataFrame:
    """One row per (scenario, arch, n, seed) of the learners and the reference: mean success,
    final distance and episode length over the run's episodes."""
    return (
        episodes.filter(pl.col("arch").is_in([*ARCHS, REFERENCE]))
        .group_by(["scenario", "arch", "n", "seed"])
        .agg(
            pl.col("success").cast(pl.Float64).mean().alias("success_rate"),
            pl.col("final_distance").mean(),
            pl.col("episode_length").cast(pl.Float64).mean(),
        )
        .sort(["scenario", "arch", "n", "seed"])
    )


def _metrics(scores: pl.DataFrame) -> list[str]:
    return [metric for metric in METRICS if metric in scores.columns]


def _archs(present: set[str]) -> list[str]:
    """The learners in ``present``, then the reference if it is there."""
    return [arch for arch in (*ARCHS, REFERENCE) if arch in present]


def score_matrices(scores: pl.DataFrame, scenario: str, metric: str) -> tuple[dict[str, np.ndarray], list[int]]:
    """arch -> [seeds, n] matrix of ``metric`` (higher is better) in ``scenario``, and the n.

    Every arch must have the same n, and the same number of seeds at every n (rliable's matrices
    are rectangular): otherwise a ValueError names the cells that break it.
    """
    part = scores.filter(pl.col("scenario") == scenario)
    sign = METRICS[metric][1]
    archs = _archs(set(part["arch"].to_list()))
    learners = part.filter(pl.col("arch") != REFERENCE)
    ns = sorted(set((learners if not learners.is_empty() else part)["n"].to_list()))
    matrices = {}
    for arch in archs:
        cells = part.filter(pl.col("arch") == arch)
        columns = [cells.filter(pl.col("n") == n).sort("seed")[metric].to_numpy() for n in ns]
        sizes = {n: column.size for n, column in zip(ns, columns)}
        if len(set(sizes.values())) != 1 or 0 in sizes.values():
            raise ValueError(f"{scenario} {arch}: seeds per n differ ({sizes}); rliable needs a complete grid")
        matrices[arch] = sign * np.column_stack(columns)
    return matrices, ns


def aggregates(scores: pl.DataFrame, n_boot: int, seed: int = 0) -> list[dict]:
    """Per (scenario, metric, arch): IQM and mean over runs x tasks with 95 % stratified-bootstrap CIs."""
    from rliable import library, metrics

    def iqm_and_mean(matrix: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(matrix), metrics.aggregate_mean(matrix)])

    rows = []
    for scenario in sorted(set(scores["scenario"].to_list())):
        for metric in _metrics(scores):
            sign = METRICS[metric][1]
            matrices, ns = score_matrices(scores, scenario, metric)
            with _global_seed(seed):
                points, intervals = library.get_interval_estimates(matrices, iqm_and_mean, reps=n_boot)
            for arch, matrix in matrices.items():
                (iqm, mean), (lows, highs) = points[arch], intervals[arch]
                # Back to the metric's own sign; a negated interval swaps its ends.
                iqm_ci = sorted((sign * lows[0], sign * highs[0]))
                mean_ci = sorted((sign * lows[1], sign * highs[1]))
                rows.append(
                    {
                        "scenario": scenario,
                        "metric": metric,
                        "arch": arch,
                        "iqm": float(sign * iqm),
                        "iqm_low": float(iqm_ci[0]),
                        "iqm_high": float(iqm_ci[1]),
                        "mean": float(sign * mean),
                        "mean_low": float(mean_ci[0]),
                        "mean_high": float(mean_ci[1]),
                        "runs": int(matrix.shape[0]),
                        "tasks": len(ns),
                    }
                )
    return rows


def improvements(
    scores: pl.DataFrame, n_boot: int, seed: int = 0, pairs: Sequence[tuple[str, str]] = ARCH_PAIRS
) -> list[dict]:
    """Per (scenario, metric, (X, Y)): rliable's P(X > Y) over tasks with its 95 % CI (success
    rates within ``TIES`` counted as ties, :func:`run_probability_of_improvement`), and the
    difference of means X - Y over runs in the metric's unit with its CI (:func:`run_mean_difference`).

    The pairs are ``pairs`` and every learner against the reference. With one run per cell on
    either trained side the CIs are None (one training has no spread between trainings).
    """
    rows = []
    for scenario in sorted(set(scores["scenario"].to_list())):
        for metric in _metrics(scores):
            matrices, ns = score_matrices(scores, scenario, metric)
            wanted = [*pairs, *((arch, REFERENCE) for arch in ARCHS)]
            present = {f"{x},{y}": (matrices[x], matrices[y]) for x, y in wanted if x in matrices and y in matrices}
            sign, (_, factor) = METRICS[metric][1], UNITS[metric]
            for key, (x_matrix, y_matrix) in present.items():
                x, y = key.split(",")
                y_fixed = y == REFERENCE
                spread = x_matrix.shape[0] > 1 and (y_fixed or y_matrix.shape[0] > 1)
                p, p_low, p_high = run_probability_of_improvement(
                    x_matrix, y_matrix, tie=TIES.get(metric, 0.0), n_boot=n_boot, seed=seed
                )
                diff, diff_low, diff_high = run_mean_difference(
                    sign * factor * x_matrix, sign * factor * y_matrix, n_boot, seed=seed, y_fixed=y_fixed
                )
                rows.append(
                    {
                        "scenario": scenario,
                        "metric": metric,
                        "x": x,
                        "y": y,
                        "p_x_better": p,
                        "ci_low": p_low if spread else None,
                        "ci_high": p_high if spread else None,
                        "difference": diff,
                        "difference_low": diff_low,
                        "difference_high": diff_high,
                        "runs_x": int(x_matrix.shape[0]),
                        "runs_y": int(y_matrix.shape[0]),
                        "tasks": len(ns),
                    }
                )
    return rows


def profile_thresholds(scores: pl.DataFrame, metric: str, points: int = 101) -> np.ndarray:
    """tau for the profiles of ``metric``: [0, 1] for success, [0, the largest distance] for distance."""
    if metric == "success_rate":
        return np.linspace(0.0, 1.0, points)
    return np.linspace(0.0, float(scores["final_distance"].max()), points)


def performance_profiles(
    scores: pl.DataFrame, scenario: str, metric: str, taus: np.ndarray, n_boot: int, seed: int = 0
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """arch -> (profile, low, high) over ``taus``: the fraction of runs x tasks with success > tau,
    or with final distance < tau, and its 95 % stratified-bootstrap band."""
    from rliable import library

    matrices, _ = score_matrices(scores, scenario, metric)
    sign = METRICS[metric][1]
    with _global_seed(seed):
        profiles, bands = library.create_performance_profile(matrices, sign * taus, reps=n_boot)
    return {arch: (profiles[arch], bands[arch][0], bands[arch][1]) for arch in matrices}


AGGREGATE_FIELDS = (
    "scenario",
    "metric",
    "arch",
    "iqm",
    "iqm_low",
    "iqm_high",
    "mean",
    "mean_low",
    "mean_high",
    "runs",
    "tasks",
)
IMPROVEMENT_FIELDS = (
    "scenario",
    "metric",
    "x",
    "y",
    "p_x_better",
    "ci_low",
    "ci_high",
    "difference",
    "difference_low",
    "difference_high",
    "runs_x",
    "runs_y",
    "tasks",
)


def write_aggregate(episodes: pl.DataFrame, out_stem: Path, figure: Path, n_boot: int, seed: int = 0) -> list[Path]:
    """STEM.md (both tables), STEM.csv (IQM and mean), STEM_improvement.csv, and the profiles figure."""
    from softarm.report.figures import performance_profiles_figure
    from softarm.report.tables import write_csv

    scores = run_scores(episodes)
    if scores.is_empty():
        raise ValueError("the lake holds no learner episodes to aggregate")
    rows, pairs = aggregates(scores, n_boot, seed), improvements(scores, n_boot, seed)
    paths = [
        out_stem.with_suffix(".md"),
        out_stem.with_suffix(".csv"),
        out_stem.with_name(out_stem.name + "_improvement.csv"),
    ]
    write_text(paths[0], aggregate_markdown(rows, pairs))
    write_csv(paths[1], rows, AGGREGATE_FIELDS)
    write_csv(paths[2], pairs, IMPROVEMENT_FIELDS)
    taus = {metric: profile_thresholds(scores, metric) for metric in PROFILE_METRICS}
    profiles = {
        (scenario, metric): performance_profiles(scores, scenario, metric, taus[metric], n_boot, seed)
        for scenario in sorted(set(scores["scenario"].to_list()))
        for metric in PROFILE_METRICS
    }
    return [*paths, performance_profiles_figure(profiles, taus, figure)]


ONE_RUN_P = "With one training per cell, P is the share of n at which that training of X beat Y's. "


def _interval(low: float | None, high: float | None, fmt) -> str:
    return "" if low is None or high is None else f" [{fmt(low)}, {fmt(high)}]"


def aggregate_markdown(rows: list[dict], pairs: list[dict]) -> str:
    fmt = {
        "success_rate": lambda v: f"{100 * v:.1f}",
        "final_distance": lambda v: f"{1000 * v:.1f}",
        "episode_length": lambda v: f"{v:.0f}",
    }
    unit = {"success_rate": "success (%)", "final_distance": "final distance (mm)", "episode_length": "length (steps)"}
    one_run = all(r["runs"] == 1 for r in rows if r["arch"] != REFERENCE)
    spread = (
        "**One training per cell: no interval is printed.** A bootstrap over one run per n has no "
        "spread between trainings to show; each value describes that training only."
        if one_run
        else "[95 % stratified-bootstrap CI] over training runs (seeds resampled within each n)."
    )
    lines = [
        "**Aggregates over runs (rliable).** A run is one training seed at one n, scored by the mean "
        "over its evaluation episodes; IQM (interquartile mean) and mean over runs x n. "
        f"{REFERENCE} is the reference controller (no training: one exact run per n). {spread}",
        "",
        "| scenario | metric | arch | IQM | mean | runs x n |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        f = fmt[r["metric"]]
        exact = r["runs"] == 1
        iqm = f(r["iqm"]) + ("" if exact else _interval(r["iqm_low"], r["iqm_high"], f))
        mean = f(r["mean"]) + ("" if exact else _interval(r["mean_low"], r["mean_high"], f))
        lines.append(
            f"| {r['scenario']} | {unit[r['metric']]} | {r['arch']} | {iqm} | {mean} | {r['runs']} x {r['tasks']} |"
        )
    lines += [
        "",
        "**Probability of improvement over runs (rliable), with the difference of means.** P(X > Y): "
        "the chance that a run of X beats a run of Y at the same n (higher success; lower final distance "
        "or episode length; a tie, or success rates within 1 percentage point, counts 1/2), averaged "
        "over n. Difference: mean over n of (mean of X's "
        "runs - mean of Y's runs), in percentage points, mm or steps (negative distance or length: X "
        f"lower). {ONE_RUN_P if one_run else ''}"
        "[95 % stratified-bootstrap CIs over runs where each trained side has several.]",
        "",
        "| scenario | metric | X | Y | P(X > Y) | difference X - Y | runs X, Y |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in pairs:
        units, _ = UNITS[r["metric"]]
        p = f"{r['p_x_better']:.2f}" + _interval(r["ci_low"], r["ci_high"], lambda v: f"{v:.2f}")
        decimals = 1 if r["metric"] != "episode_length" else 0
        d = lambda v, k=decimals: f"{v:+.{k}f}"  # noqa: E731
        diff = d(r["difference"]) + _interval(r["difference_low"], r["difference_high"], d) + f" {units}"
        runs = f"{r['runs_x']}, {r['runs_y']}"
        lines.append(f"| {r['scenario']} | {unit[r['metric']]} | {r['x']} | {r['y']} | {p} | {diff} | {runs} |")
    return "\n".join(lines) + "\n"
