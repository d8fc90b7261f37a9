"""softarm.report.plateau: each training's change over its last third, and the trend over trainings."""

import polars as pl
import pytest

from softarm.report.plateau import late_change, plateau_markdown, plateau_table, trend


def checkpoints(rows: dict[tuple[str, int], list[tuple[int, float, float]]]) -> pl.DataFrame:
    """Checkpoint scores from {(arch, seed): [(update, success_rate, final_distance_m), ...]}, n = 4."""
    return pl.DataFrame(
        [
            {"arch": arch, "n": 4, "seed": seed, "update": u, "success_rate": s, "final_distance": d}
            for (arch, seed), points in rows.items()
            for u, s, d in points
        ]
    )


def trainings_of(scores: pl.DataFrame) -> pl.DataFrame:
    return scores.select("arch", "n", "seed").unique()


def test_the_reference_is_the_last_checkpoint_at_or_before_two_thirds_of_the_final_update():
    scores = checkpoints({("ppo", 0): [(25, 0.1, 0.30), (175, 0.5, 0.10), (200, 0.6, 0.09), (300, 0.9, 0.04)]})
    change = late_change(scores).row(0, named=True)
    assert (change["from_update"], change["to_update"]) == (200, 300)  # 200 <= 2/3 * 300 < 225
    assert change["success_change_pp"] == pytest.approx(30.0)
    assert change["distance_change_mm"] == pytest.approx(-50.0)


def test_a_training_with_no_checkpoint_that_early_is_left_out_and_counted():
    scores = checkpoints(
        {("ppo", 0): [(250, 0.5, 0.1), (300, 0.9, 0.05)], ("ppo", 1): [(100, 0.2, 0.2), (300, 0.8, 0.1)]}
    )
    changes = late_change(scores)
    assert changes["seed"].to_list() == [1]
    [row] = plateau_table(changes, trainings_of(scores), n_boot=200)
    assert (row["trainings"], row["left_out"]) == (1, 1)
    assert "1 training(s) with no checkpoint that early are left out" in plateau_markdown([row])


@pytest.mark.parametrize(
    ("finals", "expected"),
    [([0.9, 0.95, 1.0], "rising"), ([0.1, 0.05, 0.0], "falling"), ([0.4, 0.6, 0.5], "flat")],
)
def test_the_trend_reads_the_interval_over_trainings(finals, expected):
    scores = checkpoints({("mappo", s): [(100, 0.5, 0.1), (300, f, 0.1)] for s, f in enumerate(finals)})
    [row] = plateau_table(late_change(scores), trainings_of(scores), n_boot=500)
    assert row["trend"] == expected
    assert row["success_low"] <= row["success_change_pp"] <= row["success_high"]
    assert row["distance_change_mm"] == pytest.approx(0.0)


def test_one_training_prints_no_interval_and_no_trend():
    scores = checkpoints({("ppo", 0): [(100, 0.5, 0.1), (300, 0.9, 0.05)]})
    [row] = plateau_table(late_change(scores), trainings_of(scores), n_boot=200)
    assert (row["success_low"], row["success_high"], row["trend"]) == (None, None, "one training")
    line = plateau_markdown([row]).splitlines()[-1]
    assert line == "| ppo | 4 | 1 | 100 -> 300 | +40.0 | -50.0 | one training |"


def test_trend_without_an_interval_and_a_bad_fraction():
    assert trend(None, None) == "one training"
    assert trend(-1.0, 2.0) == "flat"
    with pytest.raises(ValueError, match="fraction"):
        late_change(checkpoints({("ppo", 0): [(1, 0.0, 0.1)]}), fraction=1.0)
