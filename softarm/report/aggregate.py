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
  (percentage points, mm, steps), with its stratified-bootstrap CI over runs; with
  :data:`~softarm.significance.FEW_RUNS` or fewer runs on a trained side that interval is
  unreliable, and two learners get the permutation p of their training labels within each n and
  the smallest p their run counts allow beside it.

Each n is its own trainings, so the bootstrap resamples the runs of each n on their own.

The scripted controller (no training: one exact run per n) is the reference every learner is
ranked against. With one training per cell no interval is printed: a bootstrap over one run
has no spread between trainings to show, and the table says so instead.

rliable assumes that higher is better; the final distance and the episode length enter negated
and leave in their units.
Per-n comparisons on episodes (the tables' CIs, :mod:`softarm.report.improvement`: the two-level
bootstrap over seeds and episodes) are not rliable's: it works on one score per run.

rliable draws its bootstrap indices from numpy's global generator, whatever ``random_state`` it
is given; every call here runs under :func:`global_seed`, so the tables are reproducible and
the caller's generator is left as it was.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCH_PAIRS, ARCHS
from softarm.lake.summary import scores
from softarm.metrics import FINAL_DISTANCE, RUN_SCORES, SUCCESS_RATE, Metric
from softarm.report.aggregate_render import aggregate_markdown
from softarm.report.labels import POLICIES, REFERENCE, SCENARIOS
from softarm.report.plotting import save_figure
from softarm.report.render import write_csv
from softarm.significance import FEW_RUNS, smallest_permutation_p, stratified_permutation_test
from softarm.stats import global_seed, interquartile_mean, run_mean_difference, run_probability_of_improvement

PROFILE_METRICS = (SUCCESS_RATE, FINAL_DISTANCE)
"""The metrics with performance profiles."""
"""How the tables name each run score, in its unit."""


def run_scores(episodes: pl.DataFrame) -> pl.DataFrame:
    """One row per run (scenario, arch, n, seed) of the learners and the reference: its
    :func:`softarm.lake.summary.scores`."""
    return scores(episodes.filter(pl.col("arch").is_in([*ARCHS, REFERENCE])), by=("scenario", "arch", "n", "seed"))


def evaluation_mode(episodes: pl.DataFrame) -> str:
    """How ``episodes`` were scored: ``mean action``, ``sampled``, or ``mixed``."""
    modes = set(episodes["deterministic"].to_list())
    return {frozenset({True}): "mean action", frozenset({False}): "sampled"}.get(frozenset(modes), "mixed")


def _metrics(scores: pl.DataFrame) -> list[Metric]:
    return [metric for metric in RUN_SCORES if metric.name in scores.columns]


def _archs(present: set[str]) -> list[str]:
    """The learners in ``present``, then the reference if it is there."""
    return [arch for arch in (*ARCHS, REFERENCE) if arch in present]


def score_matrices(scores: pl.DataFrame, scenario: str, metric: Metric) -> tuple[dict[str, np.ndarray], list[int]]:
    """arch -> [seeds, n] matrix of ``metric`` (higher is better) in ``scenario``, and the n.

    Every arch must have the same n, and the same number of seeds at every n (rliable's matrices
    are rectangular): otherwise a ValueError names the cells that break it.
    """
    part = scores.filter(pl.col("scenario") == scenario)
    archs = _archs(set(part["arch"].to_list()))
    learners = part.filter(pl.col("arch") != REFERENCE)
    ns = sorted(set((learners if not learners.is_empty() else part)["n"].to_list()))
    matrices = {}
    for arch in archs:
        cells = part.filter(pl.col("arch") == arch)
        columns = [cells.filter(pl.col("n") == n).sort("seed")[metric.name].to_numpy() for n in ns]
        sizes = {n: column.size for n, column in zip(ns, columns)}
        if len(set(sizes.values())) != 1 or 0 in sizes.values():
            raise ValueError(f"{scenario} {arch}: seeds per n differ ({sizes}); rliable needs a complete grid")
        matrices[arch] = metric.sign * np.column_stack(columns)
    return matrices, ns


def aggregates(scores: pl.DataFrame, n_boot: int, seed: int = 0) -> list[dict]:
    """Per (scenario, metric, arch): IQM and mean over runs x tasks with 95 % stratified-bootstrap CIs."""
    from rliable import library, metrics

    def iqm_and_mean(matrix: np.ndarray) -> np.ndarray:
        return np.array([interquartile_mean(matrix), metrics.aggregate_mean(matrix)])

    rows = []
    for scenario in sorted(set(scores["scenario"].to_list())):
        for metric in _metrics(scores):
            sign = metric.sign
            matrices, ns = score_matrices(scores, scenario, metric)
            with global_seed(seed):
                points, intervals = library.get_interval_estimates(matrices, iqm_and_mean, reps=n_boot)
            for arch, matrix in matrices.items():
                (iqm, mean), (lows, highs) = points[arch], intervals[arch]
                # Back to the metric's own sign; a negated interval swaps its ends.
                iqm_ci = sorted((sign * lows[0], sign * highs[0]))
                mean_ci = sorted((sign * lows[1], sign * highs[1]))
                rows.append(
                    {
                        "scenario": scenario,
                        "metric": metric.name,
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
    scores: pl.DataFrame,
    n_boot: int,
    seed: int = 0,
    pairs: Sequence[tuple[str, str]] = ARCH_PAIRS,
    reference_scores: pl.DataFrame | None = None,
    reference_evaluation: str = "sampled",
) -> list[dict]:
    """Per (scenario, metric, (X, Y)): rliable's P(X > Y) over tasks with its 95 % CI (run scores
    within the metric's ``tie`` counted as ties, :func:`run_probability_of_improvement`), and the
    difference of means X - Y over runs in the metric's unit with its CI (:func:`run_mean_difference`).

    The pairs are ``pairs`` and every learner against the reference. With one run per cell on
    either trained side the CIs are None (one training has no spread between trainings). With
    :data:`~softarm.significance.FEW_RUNS` or fewer on a trained side (``few_runs``), two learners
    also get ``p``, the two-sided permutation test of the training labels stratified by n
    (:func:`~softarm.significance.stratified_permutation_test`), and ``p_floor``, the smallest p
    their run counts allow; against the reference (one exact run) no such test exists.

    ``reference_scores``: the learners' run scores by their mean action (and the reference's), so
    that every learner meets the deterministic reference in its evaluation mode; without them the
    learners' sampled scores are used there. Each row's ``evaluation`` says how its runs were
    scored: ``sampled`` between learners, ``reference_evaluation`` against the reference.
    """
    rows = []
    for scenario in sorted(set(scores["scenario"].to_list())):
        for metric in _metrics(scores):
            matrices, ns = score_matrices(scores, scenario, metric)
            against = matrices
            if reference_scores is not None:
                against, _ = score_matrices(reference_scores.filter(pl.col("scenario") == scenario), scenario, metric)
            present = {
                f"{x},{y}": (matrices[x], matrices[y], "sampled") for x, y in pairs if x in matrices and y in matrices
            }
            for x in ARCHS:
                if x in against and REFERENCE in against:
                    present[f"{x},{REFERENCE}"] = (against[x], against[REFERENCE], reference_evaluation)
            for key, (x_matrix, y_matrix, evaluation) in present.items():
                x, y = key.split(",")
                y_fixed = y == REFERENCE
                spread = x_matrix.shape[0] > 1 and (y_fixed or y_matrix.shape[0] > 1)
                p, p_low, p_high = run_probability_of_improvement(
                    x_matrix, y_matrix, tie=metric.tie, n_boot=n_boot, seed=seed
                )
                in_unit = metric.sign * metric.scale  # back from higher-is-better, into the unit
                diff, diff_low, diff_high = run_mean_difference(
                    in_unit * x_matrix, in_unit * y_matrix, n_boot, seed=seed, y_fixed=y_fixed
                )
                trained = [x_matrix.shape[0]] if y_fixed else [x_matrix.shape[0], y_matrix.shape[0]]
                few = spread and min(trained) <= FEW_RUNS
                test = {"p": None, "p_floor": None}
                if few and not y_fixed:  # one stratum per n: its trainings are relabelled within it
                    xs, ys = [x_matrix[:, [j]] for j in range(len(ns))], [y_matrix[:, [j]] for j in range(len(ns))]
                    test["p"] = stratified_permutation_test(xs, ys, seed=seed)[1]
                    test["p_floor"] = smallest_permutation_p([(x_matrix.shape[0], y_matrix.shape[0])] * len(ns))
                rows.append(
                    {
                        "scenario": scenario,
                        "metric": metric.name,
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
                        "few_runs": few,
                        "evaluation": evaluation,
                    }
                    | test
                )
    return rows


def profile_thresholds(scores: pl.DataFrame, metric: Metric, points: int = 101) -> np.ndarray:
    """tau (points,) for the profiles of ``metric``: [0, 1] for success, [0, the largest score] else."""
    if metric is SUCCESS_RATE:
        return np.linspace(0.0, 1.0, points)
    return np.linspace(0.0, float(scores[metric.name].max()), points)


def performance_profiles(
    scores: pl.DataFrame, scenario: str, metric: Metric, taus: np.ndarray, n_boot: int, seed: int = 0
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """arch -> (profile, low, high), each of the shape of ``taus``: the fraction of runs x tasks
    with success > tau, or with final distance < tau, and its 95 % stratified-bootstrap band."""
    from rliable import library

    matrices, _ = score_matrices(scores, scenario, metric)
    with global_seed(seed):
        profiles, bands = library.create_performance_profile(matrices, metric.sign * taus, reps=n_boot)
    return {arch: (profiles[arch], bands[arch][0], bands[arch][1]) for arch in matrices}


def profiles_figure(
    profiles: dict[tuple[str, str], dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]],
    taus: dict[str, np.ndarray],
    out: Path,
) -> Path:
    """rliable's performance profiles: per scenario (columns) and metric (rows, by name), the
    fraction of runs x n beating each threshold, per arch, with 95 % bands."""
    scenarios = [s for s in SCENARIOS.values() if any(key[0] == s.name for key in profiles)]
    fig, axes = plt.subplots(
        len(taus), len(scenarios), figsize=(4 * len(scenarios), 3.4 * len(taus)), squeeze=False, sharey="row"
    )
    for j, scenario in enumerate(scenarios):
        for i, name in enumerate(taus):
            ax, success = axes[i, j], name == SUCCESS_RATE.name
            x = 100 * taus[name] if success else taus[name]
            for arch, (profile, low, high) in profiles[(scenario.name, name)].items():
                ax.plot(x, profile, color=POLICIES[arch].colour, label=POLICIES[arch].legend)
                ax.fill_between(x, low, high, color=POLICIES[arch].colour, alpha=0.2)
            ax.set_ylim(-0.02, 1.02)
            ax.set_xlabel("success threshold tau (%)" if success else "distance threshold tau (m)")
            if i == 0:
                ax.set_title(scenario.label)
            if j == 0:
                ax.set_ylabel(
                    "fraction of runs with success > tau" if success else "fraction of runs with distance < tau"
                )
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Performance profiles over runs (seeds x n), rliable; bands: 95 % stratified bootstrap")
    return save_figure(fig, out)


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
    "p",
    "p_floor",
    "evaluation",
)


def write_aggregate(
    episodes: pl.DataFrame,
    out_stem: Path,
    figure: Path,
    n_boot: int,
    bootstrap_seed: int = 0,
    notes: str = "",
    mean_action: pl.DataFrame | None = None,
) -> list[Path]:
    """STEM.md (both tables, then ``notes``: what else differs between the archs compared),
    STEM.csv (IQM and mean), STEM_improvement.csv, and the profiles figure. ``mean_action``: the
    learners' mean-action episodes, which meet the scripted controller (:func:`improvements`)."""
    scores = run_scores(episodes)
    if scores.is_empty():
        raise ValueError("the lake holds no learner episodes to aggregate")
    scripted, learners = episodes.filter(pl.col("arch") == REFERENCE), episodes.filter(pl.col("arch") != REFERENCE)
    reference = None if mean_action is None else run_scores(pl.concat([mean_action, scripted], how="diagonal"))
    modes = (evaluation_mode(learners if mean_action is None else mean_action), evaluation_mode(scripted))
    rows = aggregates(scores, n_boot, bootstrap_seed)
    pairs = improvements(
        scores,
        n_boot,
        bootstrap_seed,
        reference_scores=reference,
        reference_evaluation=modes[0] if modes[0] == modes[1] else " against ".join(modes),
    )
    paths = [
        write_text(out_stem.with_suffix(".md"), aggregate_markdown(rows, pairs) + (f"\n{notes}\n" if notes else "")),
        write_csv(out_stem.with_suffix(".csv"), rows, AGGREGATE_FIELDS),
        write_csv(out_stem.with_name(out_stem.name + "_improvement.csv"), pairs, IMPROVEMENT_FIELDS),
    ]
    taus = {metric.name: profile_thresholds(scores, metric) for metric in PROFILE_METRICS}
    profiles = {
        (scenario, metric.name): performance_profiles(
            scores, scenario, metric, taus[metric.name], n_boot, bootstrap_seed
        )
        for scenario in sorted(set(scores["scenario"].to_list()))
        for metric in PROFILE_METRICS
    }
    return [*paths, profiles_figure(profiles, taus, figure)]
