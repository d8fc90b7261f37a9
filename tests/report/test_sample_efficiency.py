"""softarm.report.sample_efficiency: success against env steps, steps to a level, censoring."""

import math

import numpy as np
import polars as pl
import pytest

from softarm.cli import main
from softarm.report.sample_efficiency import (
    checkpoint_scores,
    level_table,
    median_with_ci,
    sample_efficiency_figure,
    sooner,
    steps_to_level,
)
from tests.report.conftest import (
    assert_rows_share_y,
    axes_grid,
    bands_of,
    scores_of_seeds,
    steps_to_level_rows,
)

STEPS_PER_UPDATE = 2016
# success per checkpoint update (25, 50, 75, 100) of each training seed
SUCCESS = {
    ("mappo", 0): [0.2, 0.95, 1.0, 1.0],
    ("mappo", 1): [0.5, 0.8, 0.9, 1.0],
    ("ppo", 0): [0.0, 0.1, 0.3, 0.6],  # never reaches 90 %: censored
    ("ppo", 1): [0.0, 0.5, 0.92, 0.95],
}
UPDATES = [25, 50, 75, 100]


def lakes(episodes_per_checkpoint: int = 20) -> tuple[pl.DataFrame, pl.DataFrame]:
    curves, training = [], []
    for (arch, seed), rates in SUCCESS.items():
        for update, rate in zip(UPDATES, rates):
            k = round(rate * episodes_per_checkpoint)
            for e in range(episodes_per_checkpoint):
                curves.append(
                    {"arch": arch, "n": 4, "seed": seed, "scenario": "nominal", "update": update, "success": e < k}
                    | {"final_distance": 0.03 if e < k else 0.3}
                )
        for update in range(1, 101):
            training.append(
                {"arch": arch, "n": 4, "seed": seed, "update": update, "env_steps": update * STEPS_PER_UPDATE}
            )
    return pl.DataFrame(curves), pl.DataFrame(training)


def test_checkpoints_are_scored_at_their_env_steps():
    scores = checkpoint_scores(*lakes())
    row = scores.filter((pl.col("arch") == "ppo") & (pl.col("seed") == 1) & (pl.col("update") == 75)).row(0, named=True)
    assert row["env_steps"] == 75 * STEPS_PER_UPDATE and row["episodes"] == 20
    assert row["success_rate"] == pytest.approx(0.9) and row["final_distance"] == pytest.approx(0.9 * 0.03 + 0.1 * 0.3)


def test_the_first_checkpoint_at_the_level_and_censoring():
    per_seed = steps_to_level(checkpoint_scores(*lakes()), 0.9)
    first = {(r["arch"], r["seed"]): r["steps_to_level"] for r in per_seed.iter_rows(named=True)}
    assert first == {
        ("mappo", 0): 50 * STEPS_PER_UPDATE,
        ("mappo", 1): 75 * STEPS_PER_UPDATE,
        ("ppo", 0): None,
        ("ppo", 1): 75 * STEPS_PER_UPDATE,
    }
    rows = {r["arch"]: r for r in level_table(per_seed, 0.9, n_boot=200)}
    assert rows["mappo"]["reached"] == 2 and rows["ppo"]["reached"] == 1
    assert rows["ppo"]["budget_steps"] == 100 * STEPS_PER_UPDATE
    assert rows["mappo"]["ci_low"] == 50 * STEPS_PER_UPDATE and rows["mappo"]["ci_high"] == 75 * STEPS_PER_UPDATE
    assert math.isinf(rows["ppo"]["ci_high"])  # one of two seeds censored: the upper bound is not measured


def test_median_of_censored_values_uses_order_statistics():
    median, low, high = median_with_ci(np.array([1.0, 2.0, 3.0, math.inf, math.inf]), n_boot=500, seed=0)
    assert median == 3.0 and low in (1.0, 2.0, 3.0) and math.isinf(high)
    assert median_with_ci(np.array([5.0, 5.0]), n_boot=50, seed=1) == (5.0, 5.0, 5.0)


def test_sooner_pools_pairs_per_n_with_ties_and_censoring_as_halves():
    table = steps_to_level_rows(
        {
            ("mappo", 2): [10.0, 20.0],
            ("ppo", 2): [30.0, None],  # every MAPPO training is sooner: P = 1 at n = 2
            ("mappo", 4): [50.0, None],
            ("ppo", 4): [50.0, None],  # one tie, one both-censored tie, 50 < inf, inf > 50: P = 1/2
            ("ppo", 8): [10.0],  # an n only one arch has does not count
        }
    )
    row = sooner(table, "mappo", "ppo", n_boot=500)
    assert row["p_x_sooner"] == pytest.approx(0.75) and row["ns"] == 2
    assert 0.5 <= row["ci_low"] <= 0.75 <= row["ci_high"] <= 1.0
    assert sooner(table, "ppo", "mappo", n_boot=500)["p_x_sooner"] == pytest.approx(0.25)
    strict = steps_to_level_rows({("mappo", 2): [1.0, 2.0], ("ppo", 2): [3.0, None]})
    dominated = sooner(strict, "mappo", "ppo", n_boot=200)
    assert (dominated["p_x_sooner"], dominated["ci_low"], dominated["ci_high"]) == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="no n has trainings of both mappo and ippo"):
        sooner(table, "mappo", "ippo", n_boot=10)


def test_a_checkpoint_without_its_training_row_is_named():
    curves, training = lakes()
    with pytest.raises(ValueError, match="no update 100 of mappo n=4 seed=0"):
        checkpoint_scores(curves, training.filter(~((pl.col("arch") == "mappo") & (pl.col("update") == 100))))


def test_cli_on_the_synthetic_lakes(synthetic_lake, tmp_path):
    args = [
        "report",
        "sample-efficiency",
        "--lake",
        str(synthetic_lake["lake"]),
        "--curves",
        str(synthetic_lake["curves"]),
    ]
    assert main([*args, "--out", str(tmp_path / "se"), "--figure", str(tmp_path / "se.png"), "--n-boot", "50"]) == 0
    table = pl.read_csv(tmp_path / "se.csv")
    assert set(table["arch"]) == {"ppo", "mappo"} and (table["seeds"] == 2).all()
    text = (tmp_path / "se.md").read_text()
    assert "median env steps" in text and "| mappo | ppo | " in text  # the pooled P(MAPPO sooner)
    assert (tmp_path / "se.png").stat().st_size > 10_000
    assert main([*args, "--out", str(tmp_path / "x"), "--figure", str(tmp_path / "x.png"), "--level", "1.5"]) == 2
    assert not (tmp_path / "x.md").exists()


def test_one_training_per_cell_prints_no_interval_over_seeds(tmp_path):
    from softarm.report.sample_efficiency import write_sample_efficiency

    curves, training = lakes()
    for frame_name in ("several", "one"):
        keep = (pl.col("seed") >= 0) if frame_name == "several" else (pl.col("seed") == 1)
        paths = write_sample_efficiency(
            curves.filter(keep), training.filter(keep), tmp_path / frame_name, tmp_path / f"{frame_name}.png", 0.9, 50
        )
        text = paths[0].read_text()
        rows = [line for line in text.splitlines() if line.startswith("| mappo") or line.startswith("| ppo")]
        if frame_name == "one":
            assert "One training per cell" in text and not any("[" in line for line in rows)
        else:
            assert "One training per cell" not in text and all("[" in line for line in rows)


def test_sample_efficiency_rows_share_their_y_axis(synthetic_lake, drawn, tmp_path):

    sample_efficiency_figure(scores_of_seeds(synthetic_lake), 0.9, tmp_path / "s.png")
    [fig] = drawn
    grid = axes_grid(fig, 2)
    assert_rows_share_y(grid)
    assert grid[0, 0].get_ylim() == (-3, 103)


@pytest.mark.parametrize("seeds", [(0,), (0, 1)], ids=["one seed", "two seeds"])
def test_sample_efficiency_draws_seed_bands_only_between_several_trainings(synthetic_lake, drawn, tmp_path, seeds):

    sample_efficiency_figure(scores_of_seeds(synthetic_lake, seeds), 0.9, tmp_path / "s.png")
    [fig] = drawn
    bands = {len(bands_of(ax)) for ax in fig.axes}
    title = fig._suptitle.get_text()
    if len(seeds) == 1:
        assert bands == {0} and "one training per cell: no band between trainings" in title
    else:
        assert bands == {2} and "bands: 95 % CI over 2 seeds" in title
