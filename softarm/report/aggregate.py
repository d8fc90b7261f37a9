"""Aggregate statistics over training runs, with rliable (Agarwal et al. 2021).

A *run* is one training (arch, n, seed) evaluated in one scenario; its score is its final
checkpoint's success rate or mean final distance over the cell's episodes. The *tasks* are
the n of the grid, so a score matrix is [seeds, n] per (scenario, arch). rliable gives:

- the interquartile mean (IQM) and the mean over runs x tasks, with stratified-bootstrap 95 %
  CIs (runs resampled within each task);
- the probability of improvement P(X > Y) of one architecture over another (Mann-Whitney per
  task, averaged over tasks), with its CI;
- performance profiles: the fraction of runs x tasks whose score beats tau, with bands.

rliable assumes that higher is better; the final distance enters negated and leaves in metres.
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

METRICS = {"success_rate": ("success", 1.0), "final_distance": ("final_distance", -1.0)}
"""Score name -> (episode column, sign that makes higher better)."""


@contextlib.contextmanager
def _global_seed(seed: int) -> Iterator[None]:
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def run_scores(episodes: pl.DataFrame) -> pl.DataFrame:
    """One row per (scenario, arch, n, seed) of the learners: mean success and final distance."""
    return (
        episodes.filter(pl.col("arch").is_in(ARCHS))
        .group_by(["scenario", "arch", "n", "seed"])
        .agg(pl.col("success").cast(pl.Float64).mean().alias("success_rate"), pl.col("final_distance").mean())
        .sort(["scenario", "arch", "n", "seed"])
    )


def score_matrices(scores: pl.DataFrame, scenario: str, metric: str) -> tuple[dict[str, np.ndarray], list[int]]:
    """arch -> [seeds, n] matrix of ``metric`` (higher is better) in ``scenario``, and the n.

    Every arch must have the same n, and the same number of seeds at every n (rliable's matrices
    are rectangular): otherwise a ValueError names the cells that break it.
    """
    part = scores.filter(pl.col("scenario") == scenario)
    sign = METRICS[metric][1]
    archs = [arch for arch in ARCHS if arch in set(part["arch"].to_list())]
    ns = sorted(set(part["n"].to_list()))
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
        for metric, (_, sign) in METRICS.items():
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
    """Per (scenario, metric, (X, Y) in ``pairs``): rliable's P(X > Y) over tasks with its 95 % CI."""
    from rliable import library, metrics

    rows = []
    for scenario in sorted(set(scores["scenario"].to_list())):
        for metric in METRICS:
            matrices, ns = score_matrices(scores, scenario, metric)
            present = {f"{x},{y}": (matrices[x], matrices[y]) for x, y in pairs if x in matrices and y in matrices}
            if not present:
                continue
            with _global_seed(seed):
                points, intervals = library.get_interval_estimates(
                    present, metrics.probability_of_improvement, reps=n_boot
                )
            for key in present:
                x, y = key.split(",")
                rows.append(
                    {
                        "scenario": scenario,
                        "metric": metric,
                        "x": x,
                        "y": y,
                        "p_x_better": float(points[key]),
                        "ci_low": float(np.ravel(intervals[key])[0]),
                        "ci_high": float(np.ravel(intervals[key])[1]),
                        "runs_x": int(present[key][0].shape[0]),
                        "runs_y": int(present[key][1].shape[0]),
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
IMPROVEMENT_FIELDS = ("scenario", "metric", "x", "y", "p_x_better", "ci_low", "ci_high", "runs_x", "runs_y", "tasks")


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
    taus = {metric: profile_thresholds(scores, metric) for metric in METRICS}
    profiles = {
        (scenario, metric): performance_profiles(scores, scenario, metric, taus[metric], n_boot, seed)
        for scenario in sorted(set(scores["scenario"].to_list()))
        for metric in METRICS
    }
    return [*paths, performance_profiles_figure(profiles, taus, figure)]


def aggregate_markdown(rows: list[dict], pairs: list[dict]) -> str:
    fmt = {"success_rate": lambda v: f"{100 * v:.1f}", "final_distance": lambda v: f"{v:.4f}"}
    unit = {"success_rate": "success (%)", "final_distance": "final distance (m)"}
    lines = [
        "**Aggregates over runs (rliable).** A run is one training seed at one n; IQM and mean over "
        "runs x n, [95 % stratified-bootstrap CI] (seeds resampled within each n).",
        "",
        "| scenario | metric | arch | IQM [95 % CI] | mean [95 % CI] | runs x n |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        f = fmt[r["metric"]]
        lines.append(
            f"| {r['scenario']} | {unit[r['metric']]} | {r['arch']} | {f(r['iqm'])} [{f(r['iqm_low'])}, "
            f"{f(r['iqm_high'])}] | {f(r['mean'])} [{f(r['mean_low'])}, {f(r['mean_high'])}] | "
            f"{r['runs']} x {r['tasks']} |"
        )
    lines += [
        "",
        "**Probability of improvement (rliable).** P(X > Y): the chance that a run of X beats a run of Y "
        "at the same n (higher success, or lower final distance), averaged over n, [95 % CI].",
        "",
        "| scenario | metric | X | Y | P(X > Y) [95 % CI] | runs X, Y |",
        "|---|---|---|---|---|---|",
    ]
    for r in pairs:
        lines.append(
            f"| {r['scenario']} | {unit[r['metric']]} | {r['x']} | {r['y']} | {r['p_x_better']:.2f} "
            f"[{r['ci_low']:.2f}, {r['ci_high']:.2f}] | {r['runs_x']}, {r['runs_y']} |"
        )
    return "\n".join(lines) + "\n"
