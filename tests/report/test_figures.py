"""Figures with error bars at the extremes of the paper budget: 10,000 of 10,000 episodes succeed, or none."""

import numpy as np
import pytest

from softarm.cli import main
from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES
from softarm.report.data import final_episodes
from softarm.report.figures import error_bars
from softarm.report.tables import summarise
from tests.report.conftest import episodes_table

EPISODES_PER_CELL = 10_000


def test_error_bars_clamp_rounding_and_pass_missing_points():
    bars = error_bars([1.0, 0.5, np.nan], [0.9996, 0.4, np.nan], [1.0 - 1.1e-16, 0.75, np.nan])
    assert bars.shape == (2, 3)
    assert bars[:, 0].tolist() == pytest.approx([0.0004, 0.0]) and bars[1, 0] == 0.0
    assert bars[:, 1].tolist() == pytest.approx([0.1, 0.25])
    assert np.isnan(bars[:, 2]).all()


@pytest.fixture(scope="module", params=[1.0, 0.0], ids=["k=t=10000", "k=0"])
def extreme_lake(request, tmp_path_factory):
    """Every cell (learners and baselines, n = 2 and 4, S1 and S2) has 10,000 episodes, all or none successful."""
    lake = tmp_path_factory.mktemp("extreme") / "lake"
    rng = np.random.default_rng(0)
    for arch, update in (("ppo", 4), ("mappo", 4), ("random", 0), ("scripted", 0)):
        for n in (2, 4):
            for scenario in ("nominal", "disturbance"):
                cell = {"arch": arch, "n": n, "seed": 0, "scenario": scenario, "update": update}
                write_table(lake, EPISODES, cell, "part-0.parquet",
                            episodes_table(rng, EPISODES_PER_CELL, request.param, 0.3, scenario))
    return lake, request.param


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
    assert main(["report", "figure", "--which", which, "--lake", str(lake), "--out", str(out), "--n-boot", "20"]) == 0
    assert out.stat().st_size > 10_000


def test_improvement_figure_renders_at_the_extremes(extreme_lake, tmp_path):
    lake, _ = extreme_lake
    figure = tmp_path / "improvement.png"
    assert main(["report", "improvement", "--lake", str(lake), "--out", str(tmp_path / "imp"),
                 "--figure", str(figure), "--n-boot", "20"]) == 0
    assert figure.stat().st_size > 10_000
