"""softarm.report.aggregate: rliable's statistics over runs, on hand-made and synthetic scores."""

import numpy as np
import polars as pl
import pytest
import scipy.stats

from softarm.cli import main
from softarm.metrics import FINAL_DISTANCE, SUCCESS_RATE
from softarm.report.aggregate import (
    aggregates,
    improvements,
    performance_profiles,
    profiles_figure,
    run_scores,
    score_matrices,
)
from softarm.report.aggregate_render import aggregate_markdown
from softarm.significance import smallest_permutation_p
from tests.report.conftest import (
    assert_rows_share_y,
    axes_grid,
)


def scores_frame(values: dict[str, np.ndarray], scenario: str = "nominal") -> pl.DataFrame:
    """arch -> [seeds, n] success rates (final distance = 1 - success) as run_scores' rows."""
    rows = []
    for arch, matrix in values.items():
        for seed, row in enumerate(matrix):
            for n, value in zip((2, 4), row):
                rows.append(
                    {
                        "scenario": scenario,
                        "arch": arch,
                        "n": n,
                        "seed": seed,
                        "success_rate": value,
                        "final_distance": 1 - value,
                    }
                )
    return pl.DataFrame(rows)


MAPPO = np.array([[0.9, 1.0], [0.8, 1.0], [1.0, 0.7], [0.95, 0.2]])
PPO = 0.15 * MAPPO  # every PPO run below every MAPPO run of its n


def test_run_scores_are_each_trainings_mean(synthetic_lake):
    from softarm.report.data import final_episodes

    episodes = final_episodes(synthetic_lake["lake"])
    scores = run_scores(episodes)
    learners = episodes.filter(pl.col("arch").is_in(["ppo", "mappo"]))
    scored = scores.filter(pl.col("arch").is_in(["ppo", "mappo"]))
    assert scored.height == learners.select("scenario", "arch", "n", "seed").unique().height
    reference = episodes.filter(pl.col("arch") == "scripted").select("scenario", "n", "seed").unique()
    assert scores.filter(pl.col("arch") == "scripted").height == reference.height > 0
    assert set(scores["arch"]) == {"ppo", "mappo", "scripted"}  # the random baseline ranks nothing
    cell = learners.filter((pl.col("arch") == "mappo") & (pl.col("n") == 4) & (pl.col("seed") == 1))
    row = scores.filter((pl.col("arch") == "mappo") & (pl.col("n") == 4) & (pl.col("seed") == 1))
    assert row.filter(pl.col("scenario") == "nominal")["success_rate"][0] == pytest.approx(
        cell.filter(pl.col("scenario") == "nominal")["success"].cast(pl.Float64).mean()
    )


def test_iqm_and_mean_with_their_intervals():
    scores = scores_frame({"mappo": MAPPO, "ppo": PPO})
    state = np.random.get_state()[1].copy()
    rows = {(r["metric"], r["arch"]): r for r in aggregates(scores, n_boot=300)}
    assert np.array_equal(np.random.get_state()[1], state)  # the caller's generator is untouched
    mappo = rows["success_rate", "mappo"]
    assert mappo["iqm"] == pytest.approx(scipy.stats.trim_mean(MAPPO, 0.25, axis=None))
    assert mappo["mean"] == pytest.approx(MAPPO.mean())
    assert mappo["runs"] == 4 and mappo["tasks"] == 2
    for row in rows.values():
        assert row["iqm_low"] <= row["iqm"] <= row["iqm_high"] and row["mean_low"] <= row["mean"] <= row["mean_high"]
    distance = rows["final_distance", "mappo"]
    assert distance["mean"] == pytest.approx((1 - MAPPO).mean()) and distance["mean_low"] > 0
    assert aggregates(scores, n_boot=300) == list(rows.values())  # seeded: the same twice


def test_probability_of_improvement_follows_the_metric_direction():
    scores = scores_frame({"mappo": MAPPO, "ppo": PPO})
    rows = {r["metric"]: r for r in improvements(scores, n_boot=200)}
    assert set(rows) == {"success_rate", "final_distance"}
    for row in rows.values():  # every MAPPO run beats every PPO run: higher success, lower distance
        assert (row["x"], row["y"]) == ("mappo", "ppo") and row["p_x_better"] == 1.0
    same = improvements(scores_frame({"mappo": MAPPO, "ppo": MAPPO}), n_boot=200)
    assert all(r["p_x_better"] == 0.5 for r in same)


def test_profiles_fall_with_the_threshold():
    scores = scores_frame({"mappo": MAPPO, "ppo": PPO})
    taus = np.linspace(0, 1, 11)
    profile, low, high = performance_profiles(scores, "nominal", SUCCESS_RATE, taus, n_boot=200)["mappo"]
    assert profile[0] == 1.0 and profile[-1] == 0.0 and np.all(np.diff(profile) <= 0)
    assert profile[5] == pytest.approx((MAPPO > 0.5).mean()) and np.all(low <= profile) and np.all(profile <= high)
    distance, _, _ = performance_profiles(scores, "nominal", FINAL_DISTANCE, taus, n_boot=200)["mappo"]
    assert distance[-1] == 1.0 and np.all(np.diff(distance) >= 0)  # fraction with distance < tau


def test_a_ragged_grid_is_named():
    scores = scores_frame({"mappo": MAPPO}).filter(~((pl.col("n") == 4) & (pl.col("seed") == 3)))
    with pytest.raises(ValueError, match=r"nominal mappo: seeds per n differ \(\{2: 4, 4: 3\}\)"):
        score_matrices(scores, "nominal", SUCCESS_RATE)


def test_cli_writes_tables_and_profiles(synthetic_lake, tmp_path):
    stem = tmp_path / "aggregate"
    args = ["report", "aggregate", "--lake", str(synthetic_lake["lake"]), "--out", str(stem)]
    assert main([*args, "--figure", str(tmp_path / "profiles.png"), "--n-boot", "50"]) == 0
    md = (tmp_path / "aggregate.md").read_text()
    assert "| nominal | success (%) | mappo |" in md and "| nominal | success (%) | mappo | ppo |" in md
    table = pl.read_csv(tmp_path / "aggregate.csv")
    # 3 scenarios x 3 metrics x (ppo, mappo, and the scripted reference with its one exact run per n)
    assert table.height == 3 * 3 * 3
    assert set(table.filter(pl.col("arch") != "scripted")["runs"]) == {2}
    assert set(table.filter(pl.col("arch") == "scripted")["runs"]) == {1}
    pairs = pl.read_csv(tmp_path / "aggregate_improvement.csv")
    assert pairs.height == 3 * 3 * 3  # mappo vs ppo, and each learner vs the reference
    assert set(zip(pairs["x"], pairs["y"])) == {("mappo", "ppo"), ("ppo", "scripted"), ("mappo", "scripted")}
    assert "| nominal | final distance (mm) | mappo | scripted |" in md and " mm |" in md
    # No provenance beside this lake: nothing can be shown equal; the scripted controller (no
    # training) is compared on its evaluation mode only, sampled here like the learners'.
    assert "- *mappo against ppo: besides arch, precision, CPU kernels, torch, code" in md
    assert "- *mappo against scripted:* nothing but arch differs" in md
    assert (tmp_path / "profiles.png").stat().st_size > 10_000


def test_the_effect_size_is_the_difference_of_run_means_in_the_metrics_unit():
    scores = scores_frame({"mappo": MAPPO, "ppo": PPO})
    rows = {r["metric"]: r for r in improvements(scores, n_boot=300)}
    success = rows["success_rate"]
    assert success["difference"] == pytest.approx(100 * (MAPPO.mean(axis=0) - PPO.mean(axis=0)).mean())
    assert success["difference_low"] < success["difference"] < success["difference_high"]
    distance = rows["final_distance"]  # final distance = 1 - success (m): MAPPO lower, in mm
    assert distance["difference"] == pytest.approx(-1000 * (MAPPO.mean(axis=0) - PPO.mean(axis=0)).mean())


def test_one_training_per_cell_prints_no_interval_and_says_so():
    one = scores_frame({"mappo": MAPPO[:1], "ppo": PPO[:1]})
    rows, pairs = aggregates(one, n_boot=100), improvements(one, n_boot=100)
    assert all(r["ci_low"] is None and r["difference_low"] is None for r in pairs)
    md = aggregate_markdown(rows, pairs)
    assert "One training per cell: no interval is printed" in md
    assert not any("[" in line for line in md.splitlines() if line.startswith("|"))
    several = aggregate_markdown(aggregates(scores_frame({"mappo": MAPPO, "ppo": PPO}), n_boot=100), [])
    assert "One training per cell" not in several and "stratified-bootstrap CI] over training runs" in several


def test_performance_profiles_rows_share_their_y_axis(drawn, tmp_path):

    taus = {"success_rate": np.linspace(0, 1, 5), "final_distance": np.linspace(0, 0.5, 5)}
    profile = np.linspace(1, 0, 5)
    profiles = {
        (scenario, metric): {"ppo": (profile, profile - 0.1, profile + 0.1), "mappo": (profile**2, profile, profile)}
        for scenario in ("nominal", "disturbance")
        for metric in taus
    }
    profiles_figure(profiles, taus, tmp_path / "p.png")
    [fig] = drawn
    assert_rows_share_y(axes_grid(fig, 2))


def test_three_runs_a_side_give_the_permutation_p_beside_an_unreliable_interval():
    three = scores_frame({"mappo": MAPPO[:3, :1], "ppo": PPO[:3, :1], "scripted": PPO[:1, :1]})  # n = 2 only
    pairs = {(r["metric"], r["x"], r["y"]): r for r in improvements(three, n_boot=200)}
    learners = pairs["success_rate", "mappo", "ppo"]
    assert learners["few_runs"] and learners["difference_low"] is not None
    # Every MAPPO run above every PPO run: the observed split and its mirror, 2 of C(6, 3) = 20.
    assert learners["p"] == pytest.approx(0.1) and learners["p_floor"] == pytest.approx(0.1)
    reference = pairs["success_rate", "mappo", "scripted"]  # one exact run: no relabelling test
    assert reference["few_runs"] and reference["p"] is None
    md = aggregate_markdown(aggregates(three, n_boot=100), list(pairs.values()))
    assert "| 3, 3 (interval unreliable; p 0.100, smallest 0.100) |" in md and "| 3, 1 (interval unreliable) |" in md
    assert "3 or fewer runs on a trained side the difference's bootstrap interval is *unreliable*" in md
    # Two n of 3 against 3: the strata's 20^2 relabellings, each with its mirror.
    two = {r["metric"]: r for r in improvements(scores_frame({"mappo": MAPPO[:3], "ppo": PPO[:3]}), n_boot=100)}
    assert two["success_rate"]["p"] == pytest.approx(smallest_permutation_p([(3, 3)] * 2)) == pytest.approx(2 / 400)
    four = improvements(scores_frame({"mappo": MAPPO, "ppo": PPO}), n_boot=100)
    assert not any(r["few_runs"] or r["p"] is not None for r in four)
    assert "unreliable" not in aggregate_markdown([], four)
