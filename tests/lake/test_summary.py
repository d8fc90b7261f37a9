"""softarm.lake.summary.scores: the run and checkpoint scores, one row per group."""

import polars as pl
import pytest

from softarm.lake.summary import scores


def test_scores_are_the_mean_of_each_groups_episodes_sorted_by_the_keys():
    episodes = pl.DataFrame(
        {
            "seed": [1, 0, 1, 0, 1],
            "success": [True, False, False, True, True],
            "final_distance": [0.01, 0.2, 0.3, 0.02, 0.04],
            "episode_length": [100, 1000, 1000, 80, 120],
        }
    )
    frame = scores(episodes, by=("seed",))
    assert frame.columns == ["seed", "episodes", "success_rate", "final_distance", "episode_length"]
    assert frame["seed"].to_list() == [0, 1] and frame["episodes"].to_list() == [2, 3]
    assert frame["success_rate"].to_list() == [0.5, pytest.approx(2 / 3)]
    assert frame["final_distance"].to_list() == pytest.approx([0.11, 0.35 / 3])
    assert frame["episode_length"].to_list() == pytest.approx([540.0, 1220 / 3])
    # A frame without a metric's column (an older lake, a hand-made table) is scored without it.
    assert scores(episodes.drop("episode_length"), by=("seed",)).columns[-1] == "final_distance"
