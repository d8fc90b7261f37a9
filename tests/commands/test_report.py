"""softarm report: one subcommand per analysis, each writing its figure at --figure."""

import pytest

from softarm.cli import main

FIGURE_ONLY = ("training-curves", "metric-vs-n", "paper-comparison", "settling-time", "snapshots")
"""The analyses that draw a figure and write no table."""


@pytest.mark.parametrize("which", FIGURE_ONLY)
def test_each_figure_is_its_analysis_subcommand(synthetic_lake, tmp_path, which):
    out = tmp_path / f"{which}.png"
    extra = {"training-curves": ["--curves", str(synthetic_lake["curves"])]}.get(which, [])
    extra += ["--n-boot", "20"] if which in ("metric-vs-n", "paper-comparison") else []
    assert main(["report", which, "--lake", str(synthetic_lake["lake"]), "--figure", str(out), *extra]) == 0
    assert out.stat().st_size > 10_000


def test_the_figure_subcommand_is_gone(tmp_path, capsys):
    with pytest.raises(SystemExit, match="2"):
        main(["report", "figure", "--which", "metric-vs-n", "--out", str(tmp_path / "m.png")])
    assert "invalid choice: 'figure'" in capsys.readouterr().err


def test_aggregate_draws_its_bootstrap_from_bootstrap_seed(synthetic_lake, tmp_path):
    """--seed/--seeds name training seeds; the bootstrap's own seed is --bootstrap-seed."""
    args = ["report", "aggregate", "--lake", str(synthetic_lake["lake"]), "--out", str(tmp_path / "a")]
    args += ["--figure", str(tmp_path / "a.png"), "--n-boot", "20"]
    tables = []
    for seed in ("1", "1", "2"):
        assert main([*args, "--bootstrap-seed", seed]) == 0
        tables.append((tmp_path / "a.csv").read_text())
    assert tables[0] == tables[1] != tables[2]
