"""Uncertainty: every mean gets a 95 % interval (pure numpy functions, used by the lake's
summary and by the report).

Episodes are nested in seeds (trainings), so bootstrap intervals resample seeds first and then
episodes within each drawn seed (a two-level bootstrap); with a single seed this reduces to the
ordinary episode bootstrap. Success rates use the Wilson score interval (:func:`wilson_interval`),
which stays inside [0, 1] and behaves at 0 % and 100 %.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence

import numpy as np


@contextlib.contextmanager
def global_seed(seed: int) -> Iterator[None]:
    """numpy's global generator seeded with ``seed`` inside the block, and as it was after it: for
    libraries that draw from it whatever they are given (rliable's bootstrap, seaborn's jitter)."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def wilson_interval(
    successes: np.ndarray | int, total: np.ndarray | int, z: float = 1.96
) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval (default 95 %) of a binomial proportion; NaN where total is 0.

    The bounds lie in [0, 1] and around the estimate, low <= k / n <= high: rounding alone would
    put the upper bound of 10,000 successes in 10,000 at 1 - 1.1e-16, below the rate (exactly 1).
    """
    k = np.asarray(successes, dtype=np.float64)
    n = np.asarray(total, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denom = 1.0 + z * z / n
        centre = (p + z * z / (2 * n)) / denom
        half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return np.clip(np.minimum(centre - half, p), 0.0, 1.0), np.clip(np.maximum(centre + half, p), 0.0, 1.0)


def _resample(groups: Sequence[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """One two-level bootstrap draw: seeds with replacement, then episodes within each."""
    picks = rng.integers(0, len(groups), size=len(groups))
    return np.concatenate([groups[i][rng.integers(0, len(groups[i]), size=len(groups[i]))] for i in picks])


def _check_groups(groups: Sequence[np.ndarray]) -> list[np.ndarray]:
    arrays = [np.asarray(g, dtype=float) for g in groups]
    if not arrays or any(a.size == 0 for a in arrays):
        raise ValueError("bootstrap needs at least one non-empty group")
    return arrays


def bootstrap_ci(
    groups: Sequence[np.ndarray],
    statistic: Callable[[np.ndarray], float] = np.mean,
    n_boot: int = 1000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """(estimate, low, high): percentile interval of ``statistic`` under the two-level bootstrap.

    ``groups`` holds one array of per-episode values per seed.
    """
    arrays = _check_groups(groups)
    rng = np.random.default_rng(seed)
    estimate = float(statistic(np.concatenate(arrays)))
    draws = np.array([statistic(_resample(arrays, rng)) for _ in range(n_boot)])
    alpha = (1 - level) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return estimate, float(min(low, estimate)), float(max(high, estimate))


def mean_difference(
    x_groups: Sequence[np.ndarray],
    y_groups: Sequence[np.ndarray],
    n_boot: int = 1000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """(estimate, low, high) of mean(X) - mean(Y) over the pooled episodes, in their unit; X and Y
    resampled independently by the two-level bootstrap (the effect size beside a probability)."""
    xs, ys = _check_groups(x_groups), _check_groups(y_groups)
    rng = np.random.default_rng(seed)
    estimate = float(np.concatenate(xs).mean() - np.concatenate(ys).mean())
    draws = np.array([_resample(xs, rng).mean() - _resample(ys, rng).mean() for _ in range(n_boot)])
    alpha = (1 - level) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return estimate, float(min(low, estimate)), float(max(high, estimate))


def run_mean_ci(
    values: np.ndarray, n_boot: int = 1000, level: float = 0.95, seed: int = 0
) -> tuple[float, float | None, float | None]:
    """(mean, low, high): the mean of one score per training run and its 95 % percentile-bootstrap
    interval over the runs; no interval (None, None) for one run, which has no spread between runs."""
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"run_mean_ci needs one score per run, got shape {values.shape}")
    estimate = float(values.mean())
    if values.size == 1:
        return estimate, None, None
    rng = np.random.default_rng(seed)
    draws = rng.choice(values, size=(n_boot, values.size), replace=True).mean(axis=1)
    alpha = (1 - level) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return estimate, float(min(low, estimate)), float(max(high, estimate))


def _run_picks(rng: np.random.Generator, shape: tuple[int, ...], groups: Sequence | None) -> np.ndarray:
    """Bootstrap indices of runs for a resampled [..., runs, tasks] matrix of ``shape``: one per
    cell without ``groups``; with them (one label per task column) one per row and group, shared by
    the group's columns, so each draw keeps whole trainings."""
    *lead, runs, tasks = shape
    if groups is None:
        return rng.integers(0, runs, size=shape)
    labels = np.asarray(list(groups))
    if labels.shape != (tasks,):
        raise ValueError(f"groups needs one label per task column ({tasks}), got {labels.shape}")
    _, column_group = np.unique(labels, return_inverse=True)
    per_group = rng.integers(0, runs, size=(column_group.max() + 1, *lead, runs))
    return np.moveaxis(per_group[column_group], 0, -1)


def _resampled_run_means(
    m: np.ndarray, n_boot: int, rng: np.random.Generator, groups: Sequence | None = None
) -> np.ndarray:
    """[n_boot, tasks]: per bootstrap draw, the mean over resampled runs of each task column of
    ``m`` [runs, tasks]. Columns of one group (``groups``, one label per column) are the same
    trainings, so a draw picks their rows together; without ``groups`` every column is
    resampled on its own (its runs are trainings of their own, as the n of a grid are)."""
    picks = _run_picks(rng, (n_boot, *m.shape), groups)
    return np.take_along_axis(m[None].repeat(n_boot, 0), picks, axis=1).mean(axis=1)


def run_mean_difference(
    x: np.ndarray,
    y: np.ndarray,
    n_boot: int = 1000,
    level: float = 0.95,
    seed: int = 0,
    y_fixed: bool = False,
    groups: Sequence | None = None,
) -> tuple[float, float | None, float | None]:
    """Mean over tasks of (mean over X's runs - mean over Y's runs) for score matrices x [runs_x,
    tasks] and y [runs_y, tasks], with a 95 % stratified-bootstrap CI (runs resampled within each
    task, X and Y independently). The interval is the spread between trainings, so it is None
    when a trained side has a single run per task: there is no such spread to measure.
    ``y_fixed``: Y is a controller without training (the scripted one), whose one run is exact.
    ``groups``: one label per task column; columns sharing a label hold the same trainings (a row
    is one training evaluated in several scenarios) and are resampled as whole rows, since one
    training's scores are correlated. Default: every column resampled on its own."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1] or 0 in x.shape or 0 in y.shape:
        raise ValueError(
            f"run_mean_difference needs [runs, tasks] matrices over the same tasks, got {x.shape}, {y.shape}"
        )
    estimate = float((x.mean(axis=0) - y.mean(axis=0)).mean())
    if x.shape[0] < 2 or (y.shape[0] < 2 and not y_fixed):
        return estimate, None, None
    rng = np.random.default_rng(seed)
    draws = (_resampled_run_means(x, n_boot, rng, groups) - _resampled_run_means(y, n_boot, rng, groups)).mean(axis=1)
    alpha = (1 - level) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return estimate, float(min(low, estimate)), float(max(high, estimate))


TIE_RTOL = 1e-9
"""The rounding allowance of a tie tolerance, relative to the larger of the tolerance and the
values compared: without it 1.00 - 0.99 (0.010000000000000009) would lie beyond a 0.01 tie."""


def within_tie(difference: np.ndarray | float, tie: float, magnitude: np.ndarray | float = 0.0) -> np.ndarray:
    """Where |difference| <= ``tie`` in floating point: the tolerance is widened by
    :data:`TIE_RTOL` times the larger of ``tie`` and ``magnitude`` (the size of the values that
    were differenced; shapes broadcast). ``tie`` 0 is exact equality, with no allowance."""
    difference = np.abs(np.asarray(difference, dtype=float))
    if tie == 0:
        return difference == 0
    return difference <= tie + TIE_RTOL * np.maximum(tie, np.abs(magnitude))


def _p_better_per_task(x: np.ndarray, y: np.ndarray, tie: float) -> np.ndarray:
    """[..., tasks]: the share of run pairs (i, j) with x_i - y_j > tie, |x_i - y_j| <= tie
    (:func:`within_tie`) counting 1/2, for x [..., runs_x, tasks] and y [..., runs_y, tasks]."""
    xi, yj = x[..., :, None, :], y[..., None, :, :]
    diff = xi - yj
    tied = within_tie(diff, tie, np.maximum(np.abs(xi), np.abs(yj)))
    return (((diff > 0) & ~tied) + 0.5 * tied).mean(axis=(-3, -2))


def run_probability_of_improvement(
    x: np.ndarray,
    y: np.ndarray,
    tie: float = 0.0,
    n_boot: int = 1000,
    level: float = 0.95,
    seed: int = 0,
    groups: Sequence | None = None,
) -> tuple[float, float, float]:
    """rliable's probability of improvement over runs (Agarwal et al. 2021) for score matrices x
    [runs_x, tasks] and y [runs_y, tasks], higher better: per task the Mann-Whitney share of
    pairs of runs with X ahead, averaged over tasks, with a 95 % stratified-bootstrap CI (runs
    resampled within each task, X and Y independently). Differences within ``tie`` count as ties
    (1/2, :func:`within_tie`); with ``tie=0`` this is rliable's ``probability_of_improvement``
    exactly. ``groups``: as in :func:`run_mean_difference`, columns of one label resampled as
    whole rows (the same trainings); default every column on its own."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1] or 0 in x.shape or 0 in y.shape:
        raise ValueError(
            f"run_probability_of_improvement needs [runs, tasks] matrices over the same tasks, got {x.shape}, {y.shape}"
        )
    estimate = float(_p_better_per_task(x, y, tie).mean())
    rng = np.random.default_rng(seed)
    draws = np.empty(n_boot)
    for b in range(n_boot):
        xb = np.take_along_axis(x, _run_picks(rng, x.shape, groups), axis=0)
        yb = np.take_along_axis(y, _run_picks(rng, y.shape, groups), axis=0)
        draws[b] = _p_better_per_task(xb, yb, tie).mean()
    alpha = (1 - level) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return estimate, float(min(low, estimate)), float(max(high, estimate))


def interquartile_mean(scores: np.ndarray) -> float:
    """rliable's interquartile mean (``aggregate_iqm``, scipy's ``trim_mean`` at 25 %) of run
    scores of any shape (e.g. [runs, tasks]), pooled: the mean of the sorted scores without the
    floor(N / 4) lowest and the floor(N / 4) highest, robust to a training that fails outright."""
    values = np.sort(np.asarray(scores, dtype=float), axis=None)
    if values.size == 0:
        raise ValueError("interquartile_mean needs at least one score")
    cut = values.size // 4
    return float(values[cut : values.size - cut].mean())


def prob_greater(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 over all pairs (the Mann-Whitney statistic over nx * ny), in O(N log N)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size == 0 or y.size == 0:
        raise ValueError("prob_greater needs non-empty samples")
    both = np.concatenate([x, y])
    order = np.argsort(both, kind="mergesort")
    ranks = np.empty(both.size)
    sorted_vals = both[order]
    # average ranks over ties, so ties count one half
    _, first, counts = np.unique(sorted_vals, return_index=True, return_counts=True)
    avg = first + (counts + 1) / 2.0
    ranks[order] = np.repeat(avg, counts)
    u = ranks[: x.size].sum() - x.size * (x.size + 1) / 2.0
    return float(u / (x.size * y.size))


def probability_of_improvement(
    x_groups: Sequence[np.ndarray],
    y_groups: Sequence[np.ndarray],
    lower_is_better: bool = False,
    n_boot: int = 1000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """(estimate, low, high) of P(X improves on Y), as in rliable (Agarwal et al., 2021).

    Computed on episodes, with X and Y resampled independently by the two-level bootstrap.
    ``lower_is_better`` flips the comparison (e.g. final distance).
    """
    xs = _check_groups(x_groups)
    ys = _check_groups(y_groups)
    sign = -1.0 if lower_is_better else 1.0
    rng = np.random.default_rng(seed)
    estimate = prob_greater(sign * np.concatenate(xs), sign * np.concatenate(ys))
    draws = np.array([prob_greater(sign * _resample(xs, rng), sign * _resample(ys, rng)) for _ in range(n_boot)])
    alpha = (1 - level) / 2
    low, high = np.quantile(draws, [alpha, 1 - alpha])
    return estimate, float(min(low, estimate)), float(max(high, estimate))


def crossover(ns: Sequence[int], wins: Sequence[bool]) -> int | None:
    """The smallest n from which the challenger wins at every larger n too; None if it never does."""
    pairs = sorted(zip(ns, wins))
    result = None
    for n, win in reversed(pairs):
        if not win:
            break
        result = n
    return result


def crossover_distribution(
    ns: Sequence[int],
    x_groups: Sequence[Sequence[np.ndarray]],
    y_groups: Sequence[Sequence[np.ndarray]],
    lower_is_better: bool = False,
    n_boot: int = 500,
    seed: int = 0,
) -> tuple[int | None, dict[int | None, float]]:
    """Crossover n (where P(X improves on Y) > 1/2 from there on) and its bootstrap distribution.

    Returns the point estimate from the data and the fraction of bootstrap draws giving each
    crossover value (``None``: no crossover within the grid).
    """
    xs = [_check_groups(g) for g in x_groups]
    ys = [_check_groups(g) for g in y_groups]
    sign = -1.0 if lower_is_better else 1.0
    point = crossover(
        ns, [prob_greater(sign * np.concatenate(x), sign * np.concatenate(y)) > 0.5 for x, y in zip(xs, ys)]
    )
    rng = np.random.default_rng(seed)
    counts: dict[int | None, int] = {}
    for _ in range(n_boot):
        wins = [prob_greater(sign * _resample(x, rng), sign * _resample(y, rng)) > 0.5 for x, y in zip(xs, ys)]
        value = crossover(ns, wins)
        counts[value] = counts.get(value, 0) + 1
    return point, {k: v / n_boot for k, v in counts.items()}
