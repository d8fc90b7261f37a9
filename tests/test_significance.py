"""The tests over training runs (softarm.significance): Holm's correction by hand, the stratified
permutation test on cases small enough to enumerate, and the difference pooled over strata."""

import numpy as np
import pytest

from softarm.significance import (
    holm,
    smallest_permutation_p,
    stratified_mean_difference,
    stratified_permutation_test,
)
from softarm.stats import run_mean_difference


def test_holm_by_hand():
    # sorted 0.01, 0.03, 0.04 times 3, 2, 1: 0.03, 0.06, 0.04; running maximum 0.03, 0.06, 0.06
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    # a test not run counts nowhere: m = 2
    adjusted = holm([None, 0.02, 0.5])
    assert adjusted[0] is None and adjusted[1:] == pytest.approx([0.04, 0.5])
    assert holm([0.6, 0.7]) == [1.0, 1.0] and holm([]) == []
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        holm([1.5])


def test_permutation_test_enumerates_a_tiny_case_by_hand():
    # X {3, 4}, Y {1, 2}: the 6 relabellings of {3, 4, 1, 2} give T = 2, -1, 0, 0, 1, -2;
    # |T| >= 2 for 2 of them: p = 1/3.
    t, p, count, exact = stratified_permutation_test([[[3.0], [4.0]]], [[[1.0], [2.0]]])
    assert (t, count, exact) == (2.0, 6, True) and p == pytest.approx(1 / 3)
    # A second stratum with no difference (2 relabellings, T = 0 each) halves T and keeps p.
    t, p, count, exact = stratified_permutation_test([[[3.0], [4.0]], [[10.0]]], [[[1.0], [2.0]], [[10.0]]])
    assert (t, count, exact) == (1.0, 12, True) and p == pytest.approx(4 / 12)


def test_permutation_test_keeps_a_run_s_tasks_together():
    # Two tasks. Run by run, X's two values sum to 2 and Y's to 0; split across tasks
    # independently, the labellings would mix them. Kept together: 4 relabellings of 2 vs 2 runs
    # of sums 2, 2, 0, 0 reach |T| = 1 (the observed and its mirror): p = 2/6.
    x, y = [[2.0, 0.0], [0.0, 2.0]], [[0.0, 0.0], [0.0, 0.0]]
    t, p, count, exact = stratified_permutation_test([x], [y])
    assert (t, count, exact) == (1.0, 6, True) and p == pytest.approx(2 / 6)


def test_five_against_five_cannot_go_below_2_in_252():
    x, y = np.arange(5.0, 10.0)[:, None], np.arange(5.0)[:, None]
    _, p, count, exact = stratified_permutation_test([x], [y])
    assert exact and count == 252 and p == pytest.approx(2 / 252)
    # Fewer draws than relabellings: Monte Carlo, (1 + hits) / (1 + N), never below 1 / (1 + N).
    _, p, count, exact = stratified_permutation_test([x], [y], n_permutations=100, seed=3)
    assert not exact and count == 100 and 1 / 101 <= p < 0.1
    again = stratified_permutation_test([x], [y], n_permutations=100, seed=3)
    assert again[1] == p  # seeded


def test_pooled_strata_reach_small_p_and_exchangeable_runs_do_not():
    rng = np.random.default_rng(0)
    xs = [rng.normal(1.0, 0.1, size=(5, 3)) for _ in range(3)]
    ys = [rng.normal(0.0, 0.1, size=(5, 3)) for _ in range(3)]
    t, p, count, exact = stratified_permutation_test(xs, ys, n_permutations=2000, seed=1)
    assert not exact and count == 2000 and t == pytest.approx(np.mean([(x - y).mean() for x, y in zip(xs, ys)]))
    assert p == pytest.approx(1 / 2001)  # 3 strata of 5 vs 5 separate as no single n could
    small = 0
    for draw in range(100):  # the same distribution on both sides: p is not small, but for chance
        xs = [rng.normal(size=(5, 3)) for _ in range(3)]
        ys = [rng.normal(size=(5, 3)) for _ in range(3)]
        small += stratified_permutation_test(xs, ys, n_permutations=500, seed=draw)[1] <= 0.05
    assert small <= 12  # about 5 expected under the null


def test_stratified_mean_difference_of_one_stratum_is_run_mean_difference():
    rng = np.random.default_rng(2)
    x, y = rng.normal(size=(5, 3)), rng.normal(size=(4, 3))
    assert stratified_mean_difference([x], [y], n_boot=300, seed=4) == run_mean_difference(
        x, y, 300, seed=4, groups=[0, 0, 0]
    )
    both = stratified_mean_difference([x, x + 1.0], [y, y], n_boot=300, seed=4)
    assert both[0] == pytest.approx((x.mean(0) - y.mean(0)).mean() + 0.5) and both[1] < both[0] < both[2]
    assert stratified_mean_difference([x[:1]], [y])[1:] == (None, None)
    with pytest.raises(ValueError, match="same tasks"):
        stratified_mean_difference([x], [y[:, :2]])


def test_stratified_mean_difference_resamples_whole_trainings():
    # Each training's scores sum to 0 over its scenarios: a draw of whole rows has mean 0 in
    # every stratum, while resampling each scenario on its own spreads it.
    x = np.array([[1.0, -1.0], [-1.0, 1.0], [3.0, -3.0]])
    y = np.zeros((2, 2))
    assert stratified_mean_difference([x, 2 * x], [y, y], n_boot=500) == (0.0, 0.0, 0.0)
    assert run_mean_difference(x, y, n_boot=500)[2] > 0.5  # the scenarios apart, as before
    # A training as good in every scenario: the pooled interval kept whole is the wider one.
    x = np.repeat(np.arange(4.0)[:, None], 3, axis=1)
    whole = stratified_mean_difference([x, x], [np.zeros((4, 3))] * 2, n_boot=2000)
    apart = run_mean_difference(np.hstack([x, x]), np.zeros((4, 6)), n_boot=2000)
    assert whole[0] == apart[0] and whole[2] - whole[1] > 1.3 * (apart[2] - apart[1])


@pytest.mark.parametrize(
    ("sizes", "floor"),
    [
        ([(3, 3), (3, 3)], 2 / 400),  # C(6, 3)^2 relabellings, each with its mirror
        ([(2, 3)], 1 / 10),  # no mirror: X's two runs cannot swap with Y's three
        ([(5, 5)] * 3, 1 / 20_001),  # 252^3 relabellings: Monte Carlo
    ],
)
def test_the_smallest_p_is_what_the_test_returns_for_the_most_extreme_scores(sizes, floor):
    # Every run of X far above every run of Y, and the strata far apart: no relabelling but the
    # observed one (and its mirror) reaches |T|.
    xs = [np.full((x, 2), 100.0 * (k + 2)) + np.arange(x)[:, None] for k, (x, _) in enumerate(sizes)]
    ys = [np.zeros((y, 2)) + np.arange(y)[:, None] for _, y in sizes]
    _, p, _, _ = stratified_permutation_test(xs, ys)
    assert p == pytest.approx(floor) and smallest_permutation_p(sizes) == pytest.approx(floor)


def test_the_smallest_p_needs_runs_of_both_sides():
    with pytest.raises(ValueError, match="smallest_permutation_p needs strata with runs of both"):
        smallest_permutation_p([(3, 0)])
