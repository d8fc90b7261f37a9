"""softarm.report.plotting: error bars, bands over seeds and their notes."""

import numpy as np
import polars as pl
import pytest

from softarm.report.data import final_episodes
from softarm.report.exploration import log_std_figure
from softarm.report.improvement import improvement, improvement_figure
from softarm.report.plotting import error_bars, seed_band, seed_band_note
from softarm.report.seeds import per_seed, per_seed_figure
from tests.report.conftest import (
    assert_rows_share_y,
    axes_grid,
)


def test_error_bars_clamp_rounding_and_pass_missing_points():
    bars = error_bars([1.0, 0.5, np.nan], [0.9996, 0.4, np.nan], [1.0 - 1.1e-16, 0.75, np.nan])
    assert bars.shape == (2, 3)
    assert bars[:, 0].tolist() == pytest.approx([0.0004, 0.0]) and bars[1, 0] == 0.0
    assert bars[:, 1].tolist() == pytest.approx([0.1, 0.25])
    assert np.isnan(bars[:, 2]).all()


def test_seed_band_of_one_seed_is_the_curve_itself():

    frame = pl.DataFrame({"update": [3, 1, 2], "mean_return": [0.3, 0.1, 0.2]})
    updates, means, lows, highs = seed_band(frame, "mean_return")
    assert updates.tolist() == [1, 2, 3] and means.tolist() == lows.tolist() == highs.tolist() == [0.1, 0.2, 0.3]


def test_seed_band_note_says_how_many_seeds():

    assert seed_band_note([]) == seed_band_note([1, 1]) == "one training per cell: no band between trainings"
    assert seed_band_note([3, 3]) == "bands: 95 % CI over 3 seeds"
    assert seed_band_note([2, 5]) == "bands: 95 % CI over 2-5 seeds"
    assert seed_band_note([1, 3]) == "bands: 95 % CI over 3 seeds; none where a cell has one training"


def test_one_row_figures_share_their_y_axis(synthetic_lake, drawn, tmp_path):

    episodes = final_episodes(synthetic_lake["lake"])
    per_seed_figure(per_seed(episodes), tmp_path / "s.png")
    improvement_figure(improvement(episodes, n_boot=20)[0], tmp_path / "i.png")
    rows = pl.DataFrame(
        [
            {"arch": arch, "n": n, "seed": 0, "update": u, "dim": d, "log_std": float(n * d - u), "p_saturated": 0.0}
            for arch in ("ppo", "mappo")
            for n in (2, 4)
            for u in (0, 5)
            for d in range(n)
        ]
    )
    log_std_figure(rows, tmp_path / "l.png")
    for fig in drawn:
        assert_rows_share_y(axes_grid(fig, 1))
