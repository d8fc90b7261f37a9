"""softarm.report.scenario_tables: Tables I and II, and the figures drawn from their cells."""

import csv

import numpy as np
import polars as pl
import pytest

from softarm.cli import main
from softarm.lake.summary import summarize
from softarm.metrics import FINAL_DISTANCE, METRICS, PAPER_METRICS, SUCCESS_RATE
from softarm.paper_data import paper_tables
from softarm.report.data import final_episodes
from softarm.report.scenario_tables import (
    MEAN_ACTION_LABEL,
    TABLE_METRICS,
    mean_action_rows,
    metric_vs_n,
    paper_comparison,
    summarise,
    table_layout,
    write_scenario_table,
)
from tests.report.conftest import (
    EPISODES_PER_CELL,
    assert_rows_share_y,
    axes_grid,
    series_of,
)

PAPER_ROWS = [(m.label, p) for m in TABLE_METRICS for p in ("Centralised", "Distributed", "Scripted (reference)")]
"""The paper's rows, then the force saturation, each with the scripted reference under the learners."""


def test_paper_data_is_complete():
    rows = paper_tables()
    assert len(rows) == 2 * 4 * 6 * 2 + 2 * 4
    cell = {(r["scenario"], r["metric"], r["policy"], r["n"]): r for r in rows}
    assert cell[("nominal", "final_distance", "distributed", 6)]["mean"] == 0.0265
    assert cell[("nominal", "final_distance", "distributed", 6)]["sd"] == 0.0002
    assert cell[("actuator_failure", "episode_length", "centralised", 8)]["mean"] == 943.2
    assert cell[("disturbance", "success_rate", "distributed", 12)]["mean"] == 96.0


def test_summary_and_layout(synthetic_lake):
    rows = summarise(final_episodes(synthetic_lake["lake"]), n_boot=100)
    success = {(r["scenario"], r["arch"], r["n"]): r for r in rows if r["metric"] == "success_rate"}
    cell = success[("nominal", "mappo", 8)]
    assert cell["episodes"] == 400 and cell["seeds"] == 2 and cell["ci_method"] == "wilson"
    assert cell["ci_low"] <= cell["mean"] <= cell["ci_high"] <= 100
    body = table_layout(rows, [("nominal", n) for n in (2, 4, 8)])
    assert [tuple(r[:2]) for r in body] == PAPER_ROWS
    assert all(len(r) == 2 + 3 for r in body)


def test_table_cli_writes_the_paper_layout(synthetic_lake, tmp_path):
    stem = tmp_path / "scenario2_3"
    assert (
        main(
            [
                "report",
                "table",
                "--which",
                "scenario2_3",
                "--lake",
                str(synthetic_lake["lake"]),
                "--out",
                str(stem),
                "--n-boot",
                "50",
            ]
        )
        == 0
    )
    md = (tmp_path / "scenario2_3.md").read_text().splitlines()
    header = [c.strip() for c in md[2].strip("|").split("|")]
    assert header == ["Metric", "Policy"] + [f"Scenario 2 n={n}" for n in (2, 4, 8)] + [
        f"Scenario 3 n={n}" for n in (2, 4, 8)
    ]
    body = [[c.strip() for c in line.strip("|").split("|")] for line in md[4:]]
    assert [tuple(r[:2]) for r in body] == PAPER_ROWS
    assert "±" in body[3][2] and "[" in body[3][2]
    tex = (tmp_path / "scenario2_3.tex").read_text()
    assert r"\begin{tabular}{|c|c|ccc|ccc|}" in tex and tex.count(r"\hline") == 7
    scripted = next(r for r in body if r[1] == "Scripted (reference)")
    assert all("[" not in cell for cell in scripted[2:])  # one deterministic episode repeated: no interval
    caption = md[0]
    assert "Trainings per cell: 2" in caption and "One training per cell" not in caption
    assert "± sd over episodes for final distance, episode length and force saturation" in caption
    with open(tmp_path / "scenario2_3.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert {r["scenario"] for r in rows} == {"disturbance", "actuator_failure"}
    assert {r["arch"] for r in rows} == {"ppo", "mappo", "random", "scripted"}


def test_filters_restrict_to_the_grid(synthetic_lake, tmp_path):
    stem = tmp_path / "scenario1"
    main(
        [
            "report",
            "table",
            "--which",
            "scenario1",
            "--lake",
            str(synthetic_lake["lake"]),
            "--out",
            str(stem),
            "--n",
            "2",
            "8",
            "--seeds",
            "0",
            "--n-boot",
            "20",
        ]
    )
    with open(tmp_path / "scenario1.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert {int(r["n"]) for r in rows} == {2, 8}
    assert {int(r["seeds"]) for r in rows if r["arch"] == "ppo"} == {1}
    caption = (tmp_path / "scenario1.md").read_text().splitlines()[0]
    assert "One training per cell: the intervals hold the spread of that training's episodes only" in caption


def test_saturation_rows_are_left_out_where_no_episode_recorded_it(synthetic_lake):
    episodes = final_episodes(synthetic_lake["lake"])
    rows = summarise(episodes, n_boot=50)
    saturation = [r for r in rows if r["metric"] == "saturation"]
    assert saturation and all(0 <= r["ci_low"] <= r["mean"] <= r["ci_high"] <= 50 for r in saturation)
    old = summarise(episodes.with_columns(pl.lit(None, pl.Float64).alias("saturation")), n_boot=50)
    assert not any(r["metric"] == "saturation" for r in old)
    body = table_layout(old, [("nominal", 2)])
    assert METRICS["saturation"].label not in {r[0] for r in body}


def test_tables_and_lake_summary_are_one_summary(synthetic_lake):
    """Table cells carry `softarm lake summary`'s numbers, and repeated episode rows count once."""
    episodes = final_episodes(synthetic_lake["lake"])
    lake = (
        summarize(episodes, by=("scenario", "arch", "n"))
        .filter((pl.col("scenario") == "nominal") & (pl.col("arch") == "mappo") & (pl.col("n") == 8))
        .row(0, named=True)
    )
    rows = summarise(pl.concat([episodes, episodes.head(50)]), n_boot=20)
    table = {r["metric"]: r for r in rows if (r["scenario"], r["arch"], r["n"]) == ("nominal", "mappo", 8)}
    assert table["success_rate"]["episodes"] == lake["episodes"] == 400
    assert table["success_rate"]["mean"] == 100 * lake["success_rate"]
    assert table["success_rate"]["ci_low"] == 100 * lake["success_low"]
    for metric in ("final_distance", "episode_length", "action_magnitude"):  # summed in another chunk order
        assert (table[metric]["mean"], table[metric]["sd"]) == pytest.approx(
            (lake[f"{metric}_mean"], lake[f"{metric}_sd"]), rel=1e-12
        )
    distance = episodes.filter((pl.col("scenario") == "nominal") & (pl.col("arch") == "mappo") & (pl.col("n") == 8))
    assert table["final_distance"]["sd"] == pytest.approx(distance["final_distance"].std(ddof=1), rel=1e-12)


def test_ablation_archs_get_their_own_rows_after_the_papers_two(synthetic_lake):
    episodes = final_episodes(synthetic_lake["lake"])
    ablation = episodes.filter(pl.col("arch") == "mappo").with_columns(pl.lit("ippo").alias("arch"))
    rows = summarise(pl.concat([ablation, episodes]), n_boot=20)
    body = table_layout(rows, [("nominal", n) for n in (2, 4, 8)])
    labels = [r[1] for r in body if r[0] == SUCCESS_RATE.label]
    assert labels == ["Centralised", "Distributed", "IPPO", "Scripted (reference)"]
    ippo = next(r for r in body if r[:2] == [SUCCESS_RATE.label, "IPPO"])
    mappo = next(r for r in body if r[:2] == [SUCCESS_RATE.label, "Distributed"])
    assert ippo[2:] == mappo[2:]  # the same episodes under another label
    # Only the archs present get rows: the paper's two alone give the paper's layout.
    assert [tuple(r[:2]) for r in table_layout(summarise(episodes, n_boot=20), [("nominal", 2)])] == PAPER_ROWS


def test_mean_action_rows_count_the_seeds_whose_deterministic_episode_succeeds(synthetic_lake, tmp_path):

    episodes = final_episodes(synthetic_lake["lake"]).filter(pl.col("scenario") == "nominal")
    # One mean-action episode per (arch, n, seed): seed 0 succeeds everywhere, seed 1 only for mappo.
    one = episodes.filter(pl.col("episode") == 0).with_columns(
        pl.lit(True).alias("deterministic"),
        ((pl.col("seed") == 0) | (pl.col("arch") == "mappo")).alias("success"),
    )
    rows = mean_action_rows(pl.concat([one, episodes.filter(~pl.col("deterministic"))]))
    cell = {(r["arch"], r["n"]): r for r in rows}
    assert (cell["ppo", 2]["succeeded"], cell["ppo", 2]["seeds"]) == (1, 2) and cell["mappo", 4]["mean"] == 1.0
    summary = summarise(episodes, n_boot=20)
    md, tex, csv_path = write_scenario_table(summary, "scenario1", tmp_path / "t", mean_action=rows)
    lines = [[c.strip() for c in line.strip("|").split("|")] for line in md.read_text().splitlines()[4:]]
    assert lines[-2][:3] == [MEAN_ACTION_LABEL, "Centralised", "1/2"] and lines[-1][:3] == [
        MEAN_ACTION_LABEL,
        "Distributed",
        "2/2",
    ]
    assert r"\multirow{2}{*}{\textbf{" + MEAN_ACTION_LABEL + "}}" in tex.read_text()
    assert "mean_action_success" in csv_path.read_text()


def test_latex_groups_any_number_of_archs_per_metric(synthetic_lake, tmp_path):

    episodes = final_episodes(synthetic_lake["lake"]).filter(pl.col("scenario") == "nominal")
    ablations = [
        episodes.filter(pl.col("arch") == "mappo").with_columns(pl.lit(a).alias("arch"))
        for a in ("ippo", "mappo_nomsg")
    ]
    _, tex, _ = write_scenario_table(
        summarise(pl.concat([episodes, *ablations]), n_boot=20), "scenario1", tmp_path / "t"
    )
    text = tex.read_text()
    # four learners and the scripted reference per metric; the paper's four metrics and the saturation
    assert text.count(r"\multirow{5}{*}") == 5 and text.count(r"\hline") == 2 + 5


def test_success_interval_contains_the_extreme_rate(extreme_lake):
    lake, p = extreme_lake
    rows = [r for r in summarise(final_episodes(lake), n_boot=20) if r["metric"] == "success_rate"]
    assert rows and all(r["episodes"] == EPISODES_PER_CELL for r in rows)
    assert all(r["mean"] == 100 * p for r in rows)
    assert all(0.0 <= r["ci_low"] <= r["mean"] <= r["ci_high"] <= 100.0 for r in rows)


@pytest.mark.parametrize("which", ["metric-vs-n", "paper-comparison", "settling-time"])
def test_figures_render_at_the_extremes(extreme_lake, tmp_path, which):
    lake, _ = extreme_lake
    out = tmp_path / f"{which}.png"
    args = ["--lake", str(lake), "--figure", str(out)]
    assert main(["report", which, *args, *(["--n-boot", "20"] if which != "settling-time" else [])]) == 0
    assert out.stat().st_size > 10_000


def test_metric_vs_n_draws_each_cell_where_the_table_puts_it(synthetic_lake, drawn, tmp_path):

    rows = summarise(final_episodes(synthetic_lake["lake"]), n_boot=20)
    metric_vs_n(rows, tmp_path / "m.png")
    [fig] = drawn
    axes = np.array(fig.axes).reshape(4, 3)  # metrics x scenarios
    assert [ax.get_title() for ax in axes[0]] == ["S1 nominal", "S2 disturbance", "S3 actuator failure"]
    assert [ax.get_ylabel() for ax in axes[:, 0]] == [m.label for m in PAPER_METRICS]
    success = series_of(axes[PAPER_METRICS.index(SUCCESS_RATE), 0])  # nominal
    assert set(success) == {"Centralised PPO", "Distributed MAPPO", "Random", "Scripted"}
    expected = {
        r["n"]: r["mean"]
        for r in rows
        if (r["scenario"], r["metric"], r["arch"]) == ("nominal", "success_rate", "mappo")
    }
    x, y = success["Distributed MAPPO"]
    assert dict(zip(x, y)) == expected and sorted(expected) == [2, 4, 8]


def test_paper_comparison_shows_ours_beside_the_published_numbers(synthetic_lake, drawn, tmp_path):

    rows = summarise(final_episodes(synthetic_lake["lake"]), n_boot=20)
    paper_comparison(rows, tmp_path / "p.png")
    [fig] = drawn
    ax = fig.axes[PAPER_METRICS.index(FINAL_DISTANCE)]
    assert ax.get_title() == FINAL_DISTANCE.label and ax.get_xlabel() == "sections n"
    series = series_of(ax)
    assert set(series) == {
        f"{who} ({src})" for who in ("Centralised PPO", "Distributed MAPPO") for src in ("ours", "paper")
    }
    paper = {
        r["n"]: r["mean"]
        for r in paper_tables()
        if (r["scenario"], r["metric"], r["policy"]) == ("nominal", "final_distance", "centralised")
    }
    x, y = series["Centralised PPO (paper)"]
    assert dict(zip(np.round(np.array(x) - 0.12, 6), y)) == paper  # drawn 0.12 right of n


def test_metric_vs_n_rows_share_their_y_axis(synthetic_lake, drawn, tmp_path):

    metric_vs_n(summarise(final_episodes(synthetic_lake["lake"]), n_boot=20), tmp_path / "m.png")
    [fig] = drawn
    assert_rows_share_y(axes_grid(fig, len(PAPER_METRICS)))
