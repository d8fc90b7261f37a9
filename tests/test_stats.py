import numpy as np
import pytest

from softarm.stats import (
    bootstrap_ci,
    crossover,
    crossover_distribution,
    prob_greater,
    probability_of_improvement,
    run_mean_ci,
    wilson_interval,
)


def test_wilson_matches_known_value():
    # 81 successes in 263 trials: Wilson 95 % interval (0.2553, 0.3662), the textbook example
    low, high = wilson_interval(81, 263)
    assert low == pytest.approx(0.2553, abs=1e-4)
    assert high == pytest.approx(0.3662, abs=1e-4)


@pytest.mark.parametrize("total", [1, 7, 1000, 10_000])
def test_wilson_bounds_are_probabilities_around_the_rate(total):
    k = np.arange(total + 1)
    low, high = wilson_interval(k, total)
    assert (0.0 <= low).all() and (low <= k / total).all() and (k / total <= high).all() and (high <= 1.0).all()
    # 0 % and 100 % exactly, where the rounded formula would give an upper bound of 1 - 1.1e-16 at 10,000 / 10,000
    assert low[0] == 0.0 and high[-1] == 1.0


def test_wilson_of_no_trials_is_nan():
    assert np.isnan(wilson_interval(0, 0)).all()


def test_bootstrap_ci_contains_the_mean():
    rng = np.random.default_rng(1)
    groups = [rng.normal(loc=s, size=300) for s in (0.0, 0.2, 0.4)]
    mean, low, high = bootstrap_ci(groups, n_boot=300)
    assert mean == pytest.approx(np.concatenate(groups).mean())
    assert low < mean < high
    assert high - low < 1.0


def test_bootstrap_over_seeds_is_wider_than_over_pooled_episodes():
    rng = np.random.default_rng(2)
    groups = [rng.normal(loc=s, size=500) for s in (0.0, 1.0, 2.0)]
    _, low, high = bootstrap_ci(groups, n_boot=300)
    _, plow, phigh = bootstrap_ci([np.concatenate(groups)], n_boot=300)
    assert high - low > 2 * (phigh - plow)


def test_bootstrap_rejects_empty():
    with pytest.raises(ValueError):
        bootstrap_ci([np.array([])])


def test_prob_greater_counts_pairs_and_ties():
    assert prob_greater(np.array([2.0, 3.0]), np.array([1.0])) == 1.0
    assert prob_greater(np.array([1.0]), np.array([1.0])) == 0.5
    x, y = np.array([1.0, 2.0, 3.0]), np.array([2.0, 2.0])
    brute = np.mean([(a > b) + 0.5 * (a == b) for a in x for b in y])
    assert prob_greater(x, y) == pytest.approx(brute)


def test_probability_of_improvement_lower_is_better():
    rng = np.random.default_rng(3)
    small, large = [rng.normal(0.0, 0.1, 200)], [rng.normal(1.0, 0.1, 200)]
    p, low, high = probability_of_improvement(small, large, lower_is_better=True, n_boot=100)
    assert p > 0.99 and low <= p <= high


def test_crossover():
    assert crossover([2, 4, 8, 12], [False, True, True, True]) == 4
    assert crossover([2, 4, 8], [True, False, True]) == 8
    assert crossover([2, 4], [False, False]) is None
    rng = np.random.default_rng(4)
    xs = [[rng.normal(m, 0.1, 100)] for m in (0.0, 1.0, 1.0)]
    ys = [[rng.normal(0.5, 0.1, 100)] for _ in range(3)]
    point, dist = crossover_distribution([2, 4, 8], xs, ys, n_boot=50)
    assert point == 4 and dist == {4: 1.0}


def test_mean_difference_is_in_the_values_unit_and_holds_its_estimate():
    from softarm.stats import mean_difference

    rng = np.random.default_rng(0)
    x = [rng.normal(0.030, 0.002, 500), rng.normal(0.031, 0.002, 500)]
    y = [rng.normal(0.028, 0.002, 500)]
    diff, low, high = mean_difference(x, y, n_boot=300)
    assert diff == pytest.approx(np.concatenate(x).mean() - y[0].mean())
    assert low <= diff <= high and low > 0  # 2.5 mm apart, well resolved


def test_run_mean_difference_has_no_interval_without_several_trainings():
    from softarm.stats import run_mean_difference

    x = np.array([[0.9, 1.0], [0.8, 0.95], [1.0, 0.9]])  # [runs, tasks]
    y = np.array([[0.5, 0.6], [0.55, 0.4], [0.6, 0.5]])
    diff, low, high = run_mean_difference(x, y, n_boot=500)
    assert diff == pytest.approx((x.mean(axis=0) - y.mean(axis=0)).mean())
    assert low <= diff <= high and low > 0
    assert run_mean_difference(x[:1], y[:1]) == (pytest.approx((x[0] - y[0]).mean()), None, None)
    assert run_mean_difference(x, y[:1])[1] is None  # a trained Y with one run: no spread to show
    fixed = run_mean_difference(x, y[:1], n_boot=500, y_fixed=True)  # the scripted controller
    assert fixed[1] is not None and fixed[1] <= fixed[0] <= fixed[2]
    with pytest.raises(ValueError, match="same tasks"):
        run_mean_difference(x, y[:, :1])


def test_run_probability_of_improvement_is_rliables_and_counts_near_ties_as_half():
    from rliable import metrics

    from softarm.stats import run_probability_of_improvement

    rng = np.random.default_rng(1)
    x, y = rng.random((5, 3)), rng.random((4, 3))
    p, low, high = run_probability_of_improvement(x, y, n_boot=300)
    assert p == pytest.approx(metrics.probability_of_improvement(x, y)) and low <= p <= high
    almost = np.array([[1.0, 0.998]]), np.array([[0.998, 1.0]])  # 100 % against 99.8 %, each way
    assert run_probability_of_improvement(*almost, n_boot=10)[0] == 0.5
    assert run_probability_of_improvement(*almost, tie=0.01, n_boot=10)[0] == 0.5
    ahead = np.array([[1.0, 1.0]]), np.array([[0.998, 0.9]])
    assert run_probability_of_improvement(*ahead, n_boot=10)[0] == 1.0
    assert run_probability_of_improvement(*ahead, tie=0.01, n_boot=10)[0] == 0.75  # a tie at n 1, a win at n 2


def test_run_mean_ci_bootstraps_over_runs_and_gives_one_run_no_interval():
    assert run_mean_ci(np.array([0.7])) == (0.7, None, None)
    mean, low, high = run_mean_ci(np.array([0.0, 1.0, 2.0, 3.0]), n_boot=2000)
    assert mean == 1.5 and 0.0 <= low < 1.5 < high <= 3.0
    assert run_mean_ci(np.full(5, 2.0))[1:] == (2.0, 2.0)
    with pytest.raises(ValueError, match="one score per run"):
        run_mean_ci(np.zeros((2, 2)))


def test_a_difference_of_exactly_the_tie_is_a_tie_in_floating_point():
    from softarm.stats import run_probability_of_improvement, within_tie

    assert 1.00 - 0.99 > 0.01  # 0.010000000000000009: a strict comparison would call it a win
    assert run_probability_of_improvement(np.array([[1.0]]), np.array([[0.99]]), tie=0.01, n_boot=10)[0] == 0.5
    assert run_probability_of_improvement(np.array([[0.99]]), np.array([[1.0]]), tie=0.01, n_boot=10)[0] == 0.5
    assert within_tie(1.00 - 0.99, 0.01, 1.0) and within_tie(100 * (1.00 - 0.99), 1.0)
    assert not within_tie(0.0101, 0.01, 1.0)  # beyond the tie by far more than rounding
    assert not within_tie(1e-12, 0.0) and within_tie(0.0, 0.0)  # no tie: exact equality only


def test_grouped_columns_resample_whole_trainings():
    from softarm.stats import run_mean_difference, run_probability_of_improvement

    # Each training's score the same in its three scenarios: resampling each scenario on its own
    # averages three independent draws and narrows the interval.
    x, y = np.repeat(np.arange(4.0)[:, None], 3, axis=1), np.zeros((4, 3))
    whole = run_mean_difference(x, y, n_boot=2000, groups=[0, 0, 0])
    apart = run_mean_difference(x, y, n_boot=2000)
    assert whole[0] == apart[0] == 1.5 and whole[2] - whole[1] > 1.3 * (apart[2] - apart[1])
    # Each training's scores sum to 0 over its scenarios: any draw of whole rows has mean 0.
    x, y = np.array([[1.0, -1.0], [-1.0, 1.0], [3.0, -3.0]]), np.zeros((2, 2))
    assert run_mean_difference(x, y, n_boot=500, groups=["a", "a"]) == (0.0, 0.0, 0.0)
    assert run_mean_difference(x, y, n_boot=500)[2] > 0.5
    # Two trainings, each ahead in one scenario: whole rows always give P = 1/2, columns apart do not.
    x, y = np.array([[1.0, 0.0], [0.0, 1.0]]), np.full((2, 2), 0.5)
    assert run_probability_of_improvement(x, y, n_boot=500, groups=[0, 0]) == (0.5, 0.5, 0.5)
    p, low, high = run_probability_of_improvement(x, y, n_boot=500)
    assert p == 0.5 and low < 0.5 < high
    # Two n (different trainings) of two scenarios each: the n are resampled independently, so
    # the interval lies between all columns apart and one draw for every column.
    x, y = np.repeat(np.arange(4.0)[:, None], 4, axis=1), np.zeros((4, 4))
    widths = [
        high - low
        for _, low, high in (run_mean_difference(x, y, n_boot=4000, groups=g) for g in (None, [2, 2, 4, 4], [0] * 4))
    ]
    assert widths[0] < widths[1] < widths[2]
    with pytest.raises(ValueError, match="one label per task column"):
        run_mean_difference(x, y, groups=[0])


def test_the_interquartile_mean_is_rliables():
    from rliable import metrics

    from softarm.stats import interquartile_mean

    # 8 scores: the 2 lowest and 2 highest dropped, mean of 3, 4, 5, 6; the failed run's 100 is out.
    assert interquartile_mean(np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 100.0]])) == 4.5
    assert interquartile_mean(np.array([50.0, 0.0, 3.0, 1.0, 2.0])) == 2.0  # floor(5 / 4) = 1 cut a side
    scores = np.random.default_rng(3).random((5, 3))
    assert interquartile_mean(scores) == pytest.approx(metrics.aggregate_iqm(scores))
    with pytest.raises(ValueError, match="at least one score"):
        interquartile_mean(np.array([]))
