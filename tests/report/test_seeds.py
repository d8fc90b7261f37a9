"""softarm.report.seeds: each training seed's success, table and strip plot."""

import csv

import numpy as np
import polars as pl
import pytest

from softarm.report.data import final_episodes
from softarm.report.labels import POLICIES
from softarm.report.plotting import scripted_reference
from softarm.report.seeds import per_seed, per_seed_figure, write_per_seed
from tests.report.conftest import (
    legend_of,
)


def test_per_seed_rows_are_each_trainings_own_summary(synthetic_lake, tmp_path):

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


def test_per_seed_figure_has_one_point_per_training(synthetic_lake, drawn, tmp_path):

    rows = per_seed(final_episodes(synthetic_lake["lake"]))
    per_seed_figure(rows, tmp_path / "s.png")
    [fig] = drawn
    assert [ax.get_title() for ax in fig.axes] == ["S1 nominal", "S2 disturbance", "S3 actuator failure"]
    nominal = fig.axes[0]
    points = np.concatenate([c.get_offsets() for c in nominal.collections])
    expected = sorted(r["success_rate"] for r in rows if r["scenario"] == "nominal")
    assert sorted(points[:, 1]) == pytest.approx(expected)
    assert [t.get_text() for t in nominal.get_legend().get_texts()] == ["Centralised PPO", "Distributed MAPPO"]


def test_per_seed_draws_the_scripted_reference_when_given(synthetic_lake, drawn, tmp_path):

    episodes = final_episodes(synthetic_lake["lake"])
    reference = scripted_reference(episodes)
    assert set(reference) == {(s, n) for s in ("nominal", "disturbance", "actuator_failure") for n in (2, 4, 8)}
    per_seed_figure(per_seed(episodes), tmp_path / "s.png", reference=reference)
    [fig] = drawn
    for ax, scenario in zip(fig.axes, ("nominal", "disturbance", "actuator_failure")):
        lines = [line for line in ax.get_lines() if line.get_color() == POLICIES["scripted"].colour]
        assert [list(line.get_ydata()) for line in lines] == [[reference[(scenario, n)]] * 2 for n in (2, 4, 8)]
        assert [np.mean(line.get_xdata()) for line in lines] == pytest.approx([0, 1, 2])  # over each n's strips
    assert legend_of(fig.axes[0]) == ["Centralised PPO", "Distributed MAPPO", "Scripted (reference)"]
    assert scripted_reference(episodes.filter(pl.col("arch") != "scripted")) == {}


def test_the_strip_plot_is_the_same_on_every_run(synthetic_lake, tmp_path):
    """seaborn jitters a strip of several seeds with numpy's global generator: seeded, and left as it was."""
    rows = per_seed(final_episodes(synthetic_lake["lake"]))
    state = np.random.get_state()[1].copy()
    per_seed_figure(rows, tmp_path / "a.png")
    np.random.seed(7)  # whatever the caller's generator holds
    per_seed_figure(rows, tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    np.random.seed(7)
    expected = np.random.random()
    np.random.seed(7)
    per_seed_figure(rows, tmp_path / "c.png")
    assert np.random.random() == expected and not np.array_equal(np.random.get_state()[1], state)
