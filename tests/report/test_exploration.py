"""softarm.report.exploration: the log-std of every action dimension, read from the checkpoints."""

import polars as pl
import pytest
import torch
from scipy.stats import norm

from softarm.cli import main
from softarm.report.exploration import SATURATION_U, log_std_figure, log_std_rows


def test_every_dimension_of_every_checkpoint(trained):
    runs = [trained[arch].parents[1] for arch in ("ppo", "mappo")]
    rows = log_std_rows(runs)
    assert rows.height == 2 * 2 * 9  # two checkpoints (updates 1, 2) x 3n dimensions, per arch
    last = rows.filter((pl.col("arch") == "mappo") & (pl.col("update") == 2)).sort("dim")
    expected = torch.load(trained["mappo"], weights_only=True)["model"]["log_std"].double().ravel()
    assert last["log_std"].to_list() == expected.tolist()  # row i of MAPPO's [n, 3] is agent i
    p = 2 * norm.sf(SATURATION_U / expected.exp().numpy())
    assert last["p_saturated"].to_numpy() == pytest.approx(p)
    assert set(rows["n"]) == {3} and set(rows["seed"]) == {0}


def test_cli_writes_the_table_and_figure(trained, tmp_path):
    runs = [str(trained[arch].parents[1]) for arch in ("ppo", "mappo")]
    assert (
        main(
            ["report", "log-std", "--runs", *runs, "--out", str(tmp_path / "ls"), "--figure", str(tmp_path / "ls.png")]
        )
        == 0
    )
    md = (tmp_path / "ls.md").read_text()
    assert "| ppo | 3 | 0 | 1 |" in md and "| mappo | 3 | 0 | 2 |" in md
    assert (tmp_path / "ls.png").stat().st_size > 10_000
    assert (
        main(
            [
                "report",
                "log-std",
                "--runs",
                str(tmp_path),
                "--out",
                str(tmp_path / "x"),
                "--figure",
                str(tmp_path / "x.png"),
            ]
        )
        == 2
    )


def test_the_figure_does_not_depend_on_the_order_of_the_rows(tmp_path):
    rows = pl.DataFrame(
        [
            {"arch": "ppo", "n": 2, "seed": seed, "update": u, "dim": d, "log_std": float(seed - d * u)}
            for seed in (0, 1, 2)
            for u in (0, 5, 10)
            for d in range(6)
        ]
    )
    log_std_figure(rows, tmp_path / "a.png")
    log_std_figure(rows.sample(fraction=1.0, shuffle=True, seed=3), tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
