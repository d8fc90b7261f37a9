import csv

import polars as pl
import pytest

from softarm.cli import main
from softarm.lake.query import summarize
from softarm.paper_data import METRIC_LABELS, paper_tables
from softarm.report.data import final_episodes
from softarm.report.tables import summarise, table_layout

PAPER_ROWS = [
    (METRIC_LABELS[m], p) for m in METRIC_LABELS for p in ("Centralised", "Distributed", "Scripted (reference)")
]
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
    assert METRIC_LABELS["saturation"] not in {r[0] for r in body}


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
    from softarm.report.tables import improvement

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
    from softarm.report.tables import effect_verdict

    assert effect_verdict("success_rate", 0.4, 0.1, 0.7) == "tie"
    assert effect_verdict("success_rate", 5.0, 2.0, 8.0) == "X better"
    assert effect_verdict("success_rate", -5.0, -8.0, -2.0) == "Y better"
    assert effect_verdict("final_distance", -2.2, -2.5, -1.9) == "X better"  # X ends 2.2 mm closer
    assert effect_verdict("final_distance", 0.3, -0.1, 0.7) == "unresolved"


def test_improvement_of_any_pair_is_the_default_one_relabelled(synthetic_lake, tmp_path):
    """P(X > Y) depends on the episodes only: the MAPPO-vs-PPO rows, with the archs renamed to
    mappo_nomsg and ippo, come back from ``pair=("mappo_nomsg", "ippo")`` value for value."""
    from softarm.report.tables import improvement, write_improvement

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


@pytest.mark.parametrize("which", ["metric-vs-n", "paper-comparison", "settling-time", "training-curves", "snapshots"])
def test_figures(synthetic_lake, tmp_path, which):
    out = tmp_path / f"{which}.png"
    assert (
        main(
            [
                "report",
                "figure",
                "--which",
                which,
                "--lake",
                str(synthetic_lake["lake"]),
                "--curves",
                str(synthetic_lake["curves"]),
                "--out",
                str(out),
                "--n-boot",
                "20",
            ]
        )
        == 0
    )
    assert out.stat().st_size > 10_000


def test_training_cost(synthetic_lake, tmp_path):
    args = [
        "report",
        "training-cost",
        "--summaries",
        *map(str, synthetic_lake["summaries"]),
        "--benchmarks",
        *map(str, synthetic_lake["benchmarks"]),
        "--out",
        str(tmp_path / "cost"),
        "--figure",
        str(tmp_path / "cost.png"),
    ]
    assert main(args) == 0
    with open(tmp_path / "cost.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 6 and float(rows[0]["job_wall_s"]) == pytest.approx(14.5)


def test_training_cost_mismatch_is_a_usage_error(synthetic_lake, tmp_path, capsys):
    args = [
        "report",
        "training-cost",
        "--summaries",
        str(synthetic_lake["summaries"][0]),
        "--benchmarks",
        *map(str, synthetic_lake["benchmarks"][:2]),
        "--out",
        str(tmp_path / "c"),
        "--figure",
        str(tmp_path / "c.png"),
    ]
    assert main(args) == 2
    assert "1 train summaries but 2 benchmark files" in capsys.readouterr().err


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


def test_per_seed_rows_are_each_trainings_own_summary(synthetic_lake, tmp_path):
    from softarm.report.tables import per_seed, write_per_seed

    episodes = final_episodes(synthetic_lake["lake"])
    rows = per_seed(episodes)
    assert {r["arch"] for r in rows} == {"ppo", "mappo"}  # baselines have no training seeds
    row = next(r for r in rows if (r["scenario"], r["arch"], r["n"], r["seed"]) == ("nominal", "mappo", 8, 1))
    mine = episodes.filter(
        (pl.col("scenario") == "nominal") & (pl.col("arch") == "mappo") & (pl.col("n") == 8) & (pl.col("seed") == 1)
    )
    assert row["episodes"] == mine.height
    assert row["success_rate"] == pytest.approx(100 * mine["success"].mean())
    assert row["success_low"] <= row["success_rate"] <= row["success_high"]
    md, csv_path = write_per_seed(rows, tmp_path / "seeds")
    line = next(ln for ln in md.read_text().splitlines() if ln.startswith("| nominal | mappo | 8 |"))
    cell = [r["success_rate"] for r in rows if (r["scenario"], r["arch"], r["n"]) == ("nominal", "mappo", 8)]
    assert f"[{min(cell):.1f}, {max(cell):.1f}]" in line and "| 2 |" in line
    assert len(list(csv.DictReader(csv_path.open()))) == len(rows)


def test_ablation_archs_get_their_own_rows_after_the_papers_two(synthetic_lake):
    episodes = final_episodes(synthetic_lake["lake"])
    ablation = episodes.filter(pl.col("arch") == "mappo").with_columns(pl.lit("ippo").alias("arch"))
    rows = summarise(pl.concat([ablation, episodes]), n_boot=20)
    body = table_layout(rows, [("nominal", n) for n in (2, 4, 8)])
    labels = [r[1] for r in body if r[0] == METRIC_LABELS["success_rate"]]
    assert labels == ["Centralised", "Distributed", "IPPO", "Scripted (reference)"]
    ippo = next(r for r in body if r[:2] == [METRIC_LABELS["success_rate"], "IPPO"])
    mappo = next(r for r in body if r[:2] == [METRIC_LABELS["success_rate"], "Distributed"])
    assert ippo[2:] == mappo[2:]  # the same episodes under another label
    # Only the archs present get rows: the paper's two alone give the paper's layout.
    assert [tuple(r[:2]) for r in table_layout(summarise(episodes, n_boot=20), [("nominal", 2)])] == PAPER_ROWS


def test_mean_action_rows_count_the_seeds_whose_deterministic_episode_succeeds(synthetic_lake, tmp_path):
    from softarm.report.tables import MEAN_ACTION_LABEL, mean_action_rows, write_scenario_table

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
    from softarm.report.tables import write_scenario_table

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
