import shutil

import numpy as np
import polars as pl

from softarm.cli import main
from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES
from softarm.report.precision import compare
from tests.report.conftest import episodes_table


def _worse_copy(synthetic_lake, tmp_path):
    """The synthetic lake, with mappo n=8's nominal episodes replaced by far worse ones (success 5 %)."""
    lake = tmp_path / "bf16"
    shutil.copytree(synthetic_lake["lake"], lake)
    rng = np.random.default_rng(1)
    for seed in (0, 1):
        cell = {"arch": "mappo", "n": 8, "seed": seed, "scenario": "nominal", "update": 4}
        write_table(lake, EPISODES, cell, "part-0.parquet", episodes_table(rng, 200, 0.05, 0.6, "nominal"))
    return lake


def test_identical_lakes_are_equal_within_noise_and_a_worse_cell_is_flagged(synthetic_lake, tmp_path):
    from softarm.report.data import final_episodes

    same = final_episodes(synthetic_lake["lake"]).filter(pl.col("scenario") == "nominal")
    rows = compare({"fp32": same, "bf16": same}, n_boot=200)
    assert [(r["arch"], r["n"]) for r in rows] == [
        ("ppo", 2),
        ("ppo", 4),
        ("ppo", 8),
        ("mappo", 2),
        ("mappo", 4),
        ("mappo", 8),
    ]
    for r in rows:
        assert r["p_bf16_better_success"] == 0.5 and r["p_bf16_better_distance"] == 0.5
        assert r["success_fp32"] == r["success_bf16"] and not r["worse_beyond_noise"]
        assert r["success_fp32_low"] <= r["success_fp32"] <= r["success_fp32_high"]
    worse = final_episodes(_worse_copy(synthetic_lake, tmp_path)).filter(pl.col("scenario") == "nominal")
    rows = {(r["arch"], r["n"]): r for r in compare({"fp32": same, "bf16": worse}, n_boot=200)}
    assert rows["mappo", 8]["worse_beyond_noise"] and rows["mappo", 8]["p_bf16_better_success_high"] < 0.5
    assert not rows["mappo", 4]["worse_beyond_noise"]


def test_report_precision_writes_table_csv_and_figure(synthetic_lake, tmp_path, capsys):
    out, fig = tmp_path / "precision", tmp_path / "precision.png"
    bf16 = _worse_copy(synthetic_lake, tmp_path)
    assert (
        main(
            [
                "report",
                "precision",
                "--fp32",
                str(synthetic_lake["lake"]),
                "--bf16",
                str(bf16),
                "--out",
                str(out),
                "--figure",
                str(fig),
                "--n-boot",
                "100",
                "--note",
                "run: test",
            ]
        )
        == 0
    )
    table = out.with_suffix(".md").read_text()
    assert "| mappo | 8 | 2 |" in table and table.rstrip().endswith("run: test")
    assert table.count("| yes |") == 1
    assert pl.read_csv(out.with_suffix(".csv")).height == 6
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_precision_names_a_missing_lake(synthetic_lake, tmp_path, capsys):
    code = main(
        [
            "report",
            "precision",
            "--fp32",
            str(synthetic_lake["lake"]),
            "--bf16",
            str(tmp_path / "nope"),
            "--out",
            str(tmp_path / "p"),
            "--figure",
            str(tmp_path / "p.png"),
        ]
    )
    assert code != 0
    assert "--bf16 lake" in capsys.readouterr().err


def test_only_seeds_of_both_precisions_are_compared_and_one_seed_is_not_judged(synthetic_lake, tmp_path):
    from softarm.report.data import final_episodes

    same = final_episodes(synthetic_lake["lake"]).filter(pl.col("scenario") == "nominal")
    worse = final_episodes(_worse_copy(synthetic_lake, tmp_path)).filter(pl.col("scenario") == "nominal")
    rows = {
        (r["arch"], r["n"]): r for r in compare({"fp32": same.filter(pl.col("seed") == 0), "bf16": worse}, n_boot=100)
    }
    cell = rows["mappo", 8]
    assert cell["seeds"] == 1 and cell["episodes_bf16"] == cell["episodes_fp32"] == 200
    assert cell["p_bf16_better_success_high"] < 0.5 and cell["worse_beyond_noise"] is None
    assert compare({"fp32": same.filter(pl.col("seed") == 0), "bf16": same.filter(pl.col("seed") == 1)}) == []
