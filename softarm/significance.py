"""Significance over training runs: tests of X against Y where the unit is the training, and the
correction over a family of them (pure numpy functions, used by the report's observability study).

- :func:`holm`: Holm's step-down adjustment of a family's p-values (the family-wise error rate);
- :func:`stratified_permutation_test`: a two-sided permutation test of the training labels,
  stratified (one stratum per n), each training's task scores kept together;
- :func:`smallest_permutation_p`: the smallest p that test can return for given strata sizes,
  whatever the scores (how few trainings can make a family's verdicts unreachable);
- :func:`stratified_mean_difference`: the effect beside it, the difference of run means pooled
  over the strata with its stratified-bootstrap interval (whole trainings resampled);
- :data:`FEW_RUNS`: from how few runs a side a run-level bootstrap interval is unreliable, so
  that the tables give the permutation p and its smallest attainable value beside it.

The intervals of single comparisons (bootstrap, probability of improvement) are in
:mod:`softarm.stats`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

FEW_RUNS = 3
"""At most this many runs on a side, a run-level bootstrap interval is unreliable: it resamples a
handful of values and comes out too narrow, and a test cannot go far (3 against 3 at one n allow
20 relabellings, the smallest two-sided p is 0.10). Tables give the permutation p and the
smallest p the run counts allow beside such an interval."""


def holm(p_values: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down adjustment of a family's p-values (controls the family-wise error rate).

    With the m p-values sorted, p_(1) <= ... <= p_(m), the adjusted p_(i) is
    max_{j <= i} min(1, (m - j + 1) p_(j)); each is returned at its input's place. None (a test
    that was not run) stays None and does not count in m.
    """
    known = [(i, float(p)) for i, p in enumerate(p_values) if p is not None]
    if any(not 0.0 <= p <= 1.0 for _, p in known):
        raise ValueError(f"holm needs p-values in [0, 1], got {[p for _, p in known]}")
    adjusted: list[float | None] = [None] * len(p_values)
    m, running = len(known), 0.0
    for rank, (i, p) in enumerate(sorted(known, key=lambda item: item[1])):
        running = max(running, min(1.0, (m - rank) * p))
        adjusted[i] = running
    return adjusted


def _strata(x_strata: Sequence[np.ndarray], y_strata: Sequence[np.ndarray], name: str) -> list[tuple]:
    """The strata as pairs of float [runs, tasks] matrices, checked: the same tasks on both sides."""
    if not x_strata or len(x_strata) != len(y_strata):
        raise ValueError(f"{name} needs the same number (>= 1) of strata for X and Y")
    pairs = []
    for x, y in zip(x_strata, y_strata):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1] or 0 in x.shape or 0 in y.shape:
            raise ValueError(f"{name} needs [runs, tasks] matrices over the same tasks, got {x.shape}, {y.shape}")
        pairs.append((x, y))
    return pairs


def stratified_mean_difference(
    x_strata: Sequence[np.ndarray],
    y_strata: Sequence[np.ndarray],
    n_boot: int = 1000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float | None, float | None]:
    """:func:`~softarm.stats.run_mean_difference` over several strata (one per n): the mean over
    strata of each stratum's mean over tasks of (mean over X's runs - mean over Y's runs), with a
    95 % bootstrap CI that resamples the runs of each stratum as whole rows (a row is one training,
    its task scores are correlated and stay together), strata and X and Y independently: one
    stratum reproduces :func:`~softarm.stats.run_mean_difference` with every column in one group,
    draw for draw. None for the interval when a stratum has a single run on a side."""
    pairs = _strata(x_strata, y_strata, "stratified_mean_difference")
    estimate = float(np.mean([(x.mean(axis=0) - y.mean(axis=0)).mean() for x, y in pairs]))
    if any(x.shape[0] < 2 or y.shape[0] < 2 for x, y in pairs):
        return estimate, None, None
    rng = np.random.default_rng(seed)

    def resampled_means(m: np.ndarray) -> np.ndarray:  # [n_boot, tasks], each draw of whole rows
        return m[rng.integers(0, m.shape[0], size=(n_boot, m.shape[0]))].mean(axis=1)

    draws = np.mean([(resampled_means(x) - resampled_means(y)).mean(axis=1) for x, y in pairs], axis=0)
    alpha = (1 - level) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return estimate, float(min(low, estimate)), float(max(high, estimate))


def _labellings(sizes: Sequence[tuple[int, int]]) -> int:
    """How many relabellings strata of ``sizes`` (runs_x, runs_y) have: the product of C(x + y, x)."""
    return math.prod(math.comb(x + y, x) for x, y in sizes)


def _labelled_statistic(z: np.ndarray, x_rows: np.ndarray) -> np.ndarray:
    """[labellings]: mean over tasks of (mean of the rows labelled X - mean of the others), for
    the pooled runs ``z`` [runs, tasks] and index sets ``x_rows`` [labellings, runs_x]."""
    total = z.sum(axis=0)
    rx, ry = x_rows.shape[1], z.shape[0] - x_rows.shape[1]
    x_sum = z[x_rows].sum(axis=1)  # [labellings, tasks]
    return (x_sum / rx - (total - x_sum) / ry).mean(axis=1)


def stratified_permutation_test(
    x_strata: Sequence[np.ndarray],
    y_strata: Sequence[np.ndarray],
    n_permutations: int = 20_000,
    seed: int = 0,
) -> tuple[float, float, int, bool]:
    """Two-sided permutation test of X against Y, stratified: (statistic, p, labellings, exact).

    Each stratum (one per n) holds X's runs ``x`` [runs_x, tasks] and Y's ``y`` [runs_y, tasks];
    a run (one training) is a row, its tasks (the scenarios it was evaluated in) stay together.
    The statistic T is the mean over strata of the mean over tasks of (mean of X's runs - mean of
    Y's runs). Under the null hypothesis that X and Y are the same distribution of trainings,
    within each stratum the labels X and Y are exchangeable: a relabelling keeps the stratum's
    runs and its counts and picks which runs_x of them are X.

    When all relabellings number at most ``n_permutations`` (the product over strata of
    C(runs_x + runs_y, runs_x)), they are enumerated and p = #{|T*| >= |T|} / their number
    (exact; the observed labelling is among them). Otherwise p is the Monte Carlo estimate over
    ``n_permutations`` labellings drawn uniformly (numpy's generator seeded by ``seed``),
    p = (1 + #{|T*| >= |T|}) / (1 + n_permutations), which is never below 1 / (1 + N) and is
    a valid p-value. |T*| >= |T| is judged with a relative tolerance of 1e-9, so a relabelling
    that gives T back up to rounding counts.
    """
    pairs = _strata(x_strata, y_strata, "stratified_permutation_test")
    if n_permutations < 1:
        raise ValueError(f"stratified_permutation_test needs n_permutations >= 1, got {n_permutations}")
    pooled = [np.vstack([x, y]) for x, y in pairs]
    observed = [np.arange(x.shape[0])[None] for x, _ in pairs]
    statistic = float(np.mean([_labelled_statistic(z, rows)[0] for z, rows in zip(pooled, observed)]))
    exact = _labellings([(x.shape[0], y.shape[0]) for x, y in pairs]) <= n_permutations
    if exact:
        per_stratum = [
            _labelled_statistic(z, np.array(list(itertools.combinations(range(z.shape[0]), x.shape[0]))))
            for z, (x, _) in zip(pooled, pairs)
        ]
        grids = np.meshgrid(*per_stratum, indexing="ij")  # every combination of the strata's labellings
        draws = np.mean([g.ravel() for g in grids], axis=0)
    else:
        rng = np.random.default_rng(seed)
        draws = np.zeros(n_permutations)
        for z, (x, _) in zip(pooled, pairs):
            order = rng.permuted(np.tile(np.arange(z.shape[0]), (n_permutations, 1)), axis=1)
            draws += _labelled_statistic(z, order[:, : x.shape[0]])
        draws /= len(pairs)
    extreme = int(np.sum(np.abs(draws) >= abs(statistic) * (1 - 1e-9)))
    p = extreme / draws.size if exact else (1 + extreme) / (1 + n_permutations)
    return statistic, float(p), int(draws.size), exact


def smallest_permutation_p(sizes: Sequence[tuple[int, int]], n_permutations: int = 20_000) -> float:
    """The smallest p :func:`stratified_permutation_test` can return for strata of ``sizes``
    (runs_x, runs_y), whatever the scores.

    Enumerated: 1/L for L relabellings, and 2/L when X and Y have as many runs in every stratum,
    because swapping the labels in every stratum is a relabelling with T* = -T. Monte Carlo:
    1 / (1 + n_permutations). Under Holm over m tests the smallest adjusted p is m times it.
    """
    if not sizes or any(x < 1 or y < 1 for x, y in sizes):
        raise ValueError(f"smallest_permutation_p needs strata with runs of both, got {list(sizes)}")
    labellings = _labellings(sizes)
    if labellings > n_permutations:
        return 1 / (1 + n_permutations)
    mirrored = all(x == y for x, y in sizes)
    return (2 if mirrored else 1) / labellings
