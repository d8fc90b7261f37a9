"""softarm.report.improvement: the episode-level comparison of two learners."""

import csv

import polars as pl
import pytest

from softarm.cli import main
from softarm.metrics import FINAL_DISTANCE, SUCCESS_RATE
from softarm.report.data import final_episodes
from softarm.report.improvement import effect_verdict, improvement, write_improvement


def test_improvement_and_crossover(synthetic_lake, tmp_path):
    assert (
        main(
            [
                "report",
                "improvement",
                "--lake",
                str(synthetic_lake["lake"]),
                "--out",
                str(tmp_path / "imp"),
                "--figure",
                str(tmp_path / "imp.png"),
                "--n-boot",
                "100",
            ]
        )
        == 0
    )
    with open(tmp_path / "imp.csv") as handle:
        rows = {(r["scenario"], r["metric"], int(r["n"])): float(r["p_mappo_better"]) for r in csv.DictReader(handle)}
    assert rows[("nominal", "success_rate", 2)] < 0.5 < rows[("nominal", "success_rate", 8)]
    md = (tmp_path / "imp.md").read_text()
    assert "| nominal | success_rate | 4 |" in md and "Mann-Whitney" in md and " pp |" in md and " mm |" in md
    assert (tmp_path / "imp.png").stat().st_size > 0


def test_improvement_pairs_each_probability_with_the_difference_in_units(synthetic_lake):

    episodes = final_episodes(synthetic_lake["lake"])
    rows, _ = improvement(episodes, n_boot=100)
    for r in rows:
        cell = episodes.filter((pl.col("scenario") == r["scenario"]) & (pl.col("n") == r["n"]))
        column, factor = ("final_distance", 1000) if r["metric"] == "final_distance" else ("success", 100)
        means = {a: cell.filter(pl.col("arch") == a)[column].cast(pl.Float64).mean() for a in ("mappo", "ppo")}
        assert r["difference"] == pytest.approx(factor * (means["mappo"] - means["ppo"]))
        assert r["difference_low"] <= r["difference"] <= r["difference_high"]
        assert r["unit"] == ("mm" if r["metric"] == "final_distance" else "pp")
        if r["metric"] == "success_rate" and abs(r["difference"]) < 1.0:
            assert r["verdict"] == "tie"


def test_effect_verdict_counts_small_success_differences_as_ties():

    assert effect_verdict(SUCCESS_RATE, 0.4, 0.1, 0.7) == "tie"
    assert effect_verdict(SUCCESS_RATE, 5.0, 2.0, 8.0) == "X better"
    assert effect_verdict(SUCCESS_RATE, -5.0, -8.0, -2.0) == "Y better"
    assert effect_verdict(FINAL_DISTANCE, -2.2, -2.5, -1.9) == "X better"  # X ends 2.2 mm closer
    one_pp = 100 * (1.00 - 0.99)  # 1.0000000000000009: exactly the tie, up to rounding
    assert effect_verdict(SUCCESS_RATE, one_pp, 0.5, 1.5) == "tie"
    assert effect_verdict(SUCCESS_RATE, -one_pp, -1.5, -0.5) == "tie"
    assert effect_verdict(SUCCESS_RATE, 1.1, 0.5, 1.5) == "X better"
    assert effect_verdict(FINAL_DISTANCE, 0.3, -0.1, 0.7) == "unresolved"


def test_improvement_of_any_pair_is_the_default_one_relabelled(synthetic_lake, tmp_path):
    """P(X > Y) depends on the episodes only: the MAPPO-vs-PPO rows, with the archs renamed to
    mappo_nomsg and ippo, come back from ``pair=("mappo_nomsg", "ippo")`` value for value."""

    episodes = final_episodes(synthetic_lake["lake"])
    renamed = episodes.with_columns(pl.col("arch").replace({"mappo": "mappo_nomsg", "ppo": "ippo"}))
    rows, crossings = improvement(episodes, n_boot=100)
    pair_rows, pair_crossings = improvement(renamed, n_boot=100, pair=("mappo_nomsg", "ippo"))
    assert len(rows) == len(pair_rows) == 3 * 2 * 3 and pair_crossings == crossings
    for row, pair_row in zip(rows, pair_rows, strict=True):
        assert pair_row["p_mappo_nomsg_better"] == row["p_mappo_better"]
        assert (pair_row["episodes_ippo"], pair_row["episodes_mappo_nomsg"]) == (
            row["episodes_ppo"],
            row["episodes_mappo"],
        )
    assert improvement(renamed, n_boot=100) == ([], [])
    md, csv_path, _ = write_improvement(pair_rows, pair_crossings, tmp_path / "imp", ("mappo_nomsg", "ippo"))
    assert "comparison of MAPPO without messages (X) with independent PPO" in md.read_text()
    assert csv_path.read_text().splitlines()[0].split(",")[3] == "p_mappo_nomsg_better"


def test_improvement_cli_refuses_a_pair_it_cannot_compare(synthetic_lake, tmp_path, capsys):
    args = ["report", "improvement", "--lake", str(synthetic_lake["lake"]), "--out", str(tmp_path / "imp")]
    args += ["--figure", str(tmp_path / "imp.png"), "--n-boot", "10"]
    assert main([*args, "--pair", "mappo", "mappo"]) == 2
    assert "--pair needs two different learners; got 'mappo' twice" in capsys.readouterr().err
    assert main([*args, "--pair", "mappo", "ippo"]) == 2
    assert "no (scenario, n) with both mappo and ippo evaluations" in capsys.readouterr().err
    assert not (tmp_path / "imp.md").exists()


def test_improvement_figure_renders_at_the_extremes(extreme_lake, tmp_path):
    lake, _ = extreme_lake
    figure = tmp_path / "improvement.png"
    assert (
        main(
            [
                "report",
                "improvement",
                "--lake",
                str(lake),
                "--out",
                str(tmp_path / "imp"),
                "--figure",
                str(figure),
                "--n-boot",
                "20",
            ]
        )
        == 0
    )
    assert figure.stat().st_size > 10_000
