"""The workspace analysis (task family; softarm.report.workspace and its binned views in
softarm.report.workspace_maps): its numbers on small frames with known answers, its figures, and
``softarm report workspace`` on a sampled-target lake and on a fixed-target one."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import polars as pl
import pyarrow as pa
import pytest

from softarm.cli import main
from softarm.envs.task import arc_tip
from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES
from softarm.report.labels import POLICIES, REFERENCE_LABEL
from softarm.report.workspace import summary_markdown, workspace_summary
from softarm.report.workspace_maps import (
    bin_index,
    distance_edges,
    distance_figure,
    family_edges,
    rest_distance,
    success_by_distance,
    success_map,
    success_map_figure,
)
from tests.report.conftest import SCENARIOS, episodes_table, legend_of

THETA, PHI = (0.3, 1.5), (0.0, 2 * math.pi)


def episodes(rows: list[tuple]) -> pl.DataFrame:
    """Episodes of (arch, n, seed, success, theta, phi[, settle_step]) in the nominal scenario, each
    with its target on the family of a 1 m rod and fixed distances."""
    records = []
    for row in rows:
        arch, n, seed, success, theta, phi = row[:6]
        x, y, z = arc_tip(theta, phi, 1.0)
        records.append(
            {
                "scenario": "nominal",
                "arch": arch,
                "n": n,
                "seed": seed,
                "success": success,
                "final_distance": 0.02 if success else 0.2,
                "settle_step": row[6] if len(row) > 6 else (300 if success else None),
                "mean_distance": 0.1,
                "within_fraction": 0.25 if success else 0.0,
                "target_x": x,
                "target_y": y,
                "target_z": z,
                "target_theta": theta,
                "target_phi": phi,
            }
        )
    return pl.DataFrame(records, schema_overrides={"settle_step": pl.Int64})


def cell(rows: list[dict], metric: str, arch: str = "ppo") -> dict:
    (row,) = [r for r in rows if r["metric"] == metric and r["arch"] == arch]
    return row


def test_a_bins_success_is_the_mean_over_trainings_of_each_ones_rate():
    # Bin (0, 0): seed 0 succeeds in 1 of its 4 episodes there, seed 1 in its 1 of 1: (0.25 + 1) / 2,
    # not the pooled 2 / 5. Bin (5, 7) only seed 0 has episodes in (its rate alone).
    frame = episodes(
        [("ppo", 2, 0, k == 0, 0.35, 0.1) for k in range(4)]
        + [("ppo", 2, 1, True, 0.4, 0.2), ("ppo", 2, 0, True, 1.45, 6.2), ("ppo", 2, 0, False, 1.45, 6.1)]
    )
    theta_edges, phi_edges = family_edges(THETA, PHI, 6, 8)
    rows = {(r["theta_bin"], r["phi_bin"]): r for r in success_map(frame, theta_edges, phi_edges)}
    assert set(rows) == {(0, 0), (5, 7)}
    assert rows[(0, 0)]["success_rate"] == pytest.approx(0.625)
    assert (rows[(0, 0)]["runs"], rows[(0, 0)]["episodes"]) == (2, 5)
    assert rows[(5, 7)]["success_rate"] == pytest.approx(0.5)
    assert rows[(5, 7)]["runs"] == 1


def test_the_bins_cover_the_family_ends_included():
    theta_edges, phi_edges = family_edges(THETA, PHI, 6, 8)
    assert theta_edges[[0, -1]].tolist() == [0.3, 1.5]
    assert bin_index(np.array([0.3, 0.5, 1.5]), theta_edges).tolist() == [0, 1, 5]  # the top edge: the last bin
    assert bin_index(np.array([2 * math.pi]), phi_edges).tolist() == [7]


def test_the_distance_from_the_rest_tip_of_a_known_theta():
    # The arc of theta = 1 rad of a 1 m rod ends at (sin 1, 1 - cos 1, 0) rotated by phi about +x;
    # the rest tip is (1, 0, 0), so the distance is hypot(1 - sin 1, 1 - cos 1) whatever phi.
    expected = math.hypot(1 - math.sin(1), 1 - math.cos(1))
    for phi in (0.0, 1.0, 4.0):
        assert rest_distance(arc_tip(1.0, phi, 1.0), 1.0) == pytest.approx(expected)
    assert rest_distance(arc_tip(1.0, 0.3, 2.0), 2.0) == pytest.approx(2 * expected)  # it scales with L
    assert rest_distance(arc_tip(0.0, 0.0, 1.0), 1.0) == pytest.approx(0.0)
    edges = distance_edges(THETA, 1.0, 6)
    assert edges[0] == pytest.approx(math.hypot(1 - math.sin(0.3) / 0.3, (1 - math.cos(0.3)) / 0.3))
    assert edges[-1] == pytest.approx(math.hypot(1 - math.sin(1.5) / 1.5, (1 - math.cos(1.5)) / 1.5))


def test_the_summary_is_the_mean_over_training_runs_with_a_bootstrap_interval():
    # Seed 0: 1 success in 4 (settles at 200); seed 1: 2 in 2 (at 400, 600). Mean over runs: (0.25 + 1) / 2.
    frame = episodes(
        [("ppo", 2, 0, True, 0.5, 1.0, 200)]
        + [("ppo", 2, 0, False, 0.5, 1.0)] * 3
        + [("ppo", 2, 1, True, 0.5, 1.0, 400), ("ppo", 2, 1, True, 0.5, 1.0, 600)]
    )
    rows = workspace_summary(frame, n_boot=200)
    success = cell(rows, "success_rate")
    assert success["value"] == pytest.approx(0.625)
    assert success["low"] <= 0.625 <= success["high"] and success["low"] < success["high"]
    assert (success["runs"], success["trainings"], success["episodes"]) == (2, 2, 6)
    settle = cell(rows, "settle_step")
    assert settle["value"] == pytest.approx((200 + 500) / 2)  # each run's mean over its settled episodes
    assert cell(rows, "within_fraction")["value"] == pytest.approx((0.25 / 4 + 0.25) / 2)
    text = summary_markdown(rows, 200)
    assert "over the cell's 2 training runs" in text and "200 draws" in text
    assert "| nominal | Centralised | 2 | 2 trainings | 62.5 [" in text


def test_one_training_prints_no_interval():
    frame = episodes([("ppo", 2, 0, True, 0.5, 1.0), ("ppo", 2, 0, False, 0.5, 1.0)])
    rows = workspace_summary(frame, n_boot=200)
    assert cell(rows, "success_rate")["low"] is None and cell(rows, "success_rate")["high"] is None
    text = summary_markdown(rows, 200)
    assert "**One training per cell: no interval is printed**" in text
    (line,) = [line for line in text.splitlines() if line.startswith("| nominal")]
    assert "one training" in line and "[" not in line
    assert "| 50.0 |" in line


def test_a_baseline_is_the_mean_over_its_episodes_without_an_interval():
    frame = episodes(
        [("scripted", 2, 0, k < 3, 0.5, 1.0) for k in range(4)] + [("ppo", 2, s, s == 0, 0.5, 1.0) for s in (0, 1)]
    )
    rows = workspace_summary(frame, n_boot=200)
    scripted = cell(rows, "success_rate", "scripted")
    assert scripted["value"] == pytest.approx(0.75)
    assert (scripted["low"], scripted["high"], scripted["trainings"]) == (None, None, 0)
    (line,) = [line for line in summary_markdown(rows, 200).splitlines() if "Scripted" in line]
    assert "baseline (episodes)" in line and "| 75.0 |" in line and "[" not in line


def test_success_by_distance_has_a_band_over_trainings_only_where_there_are_several():
    frame = episodes([("ppo", 2, s, s == 0, 0.5, 1.0) for s in (0, 1, 2)] + [("scripted", 2, 0, True, 0.5, 1.0)])
    edges = distance_edges(THETA, 1.0, 6)
    rows = {r["arch"]: r for r in success_by_distance(frame, edges, 1.0, n_boot=200)}
    assert rows["ppo"]["success_rate"] == pytest.approx(1 / 3)
    assert rows["ppo"]["low"] <= 1 / 3 <= rows["ppo"]["high"] and rows["ppo"]["runs"] == 3
    assert rows["scripted"]["low"] is None
    theta_05 = rest_distance(arc_tip(0.5, 1.0, 1.0), 1.0)
    assert rows["ppo"]["distance_low"] <= theta_05 <= rows["ppo"]["distance_high"]


def test_the_figures_draw_a_panel_per_learner_and_n_and_the_scripted_reference(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from softarm.report import workspace_maps

    kept = []
    monkeypatch.setattr(workspace_maps, "save_figure", lambda fig, out: kept.append(fig) or out)
    frame = episodes(
        [(arch, n, s, s == 0, 0.5 + 0.2 * s, 1.0) for arch in ("ppo", "mappo") for n in (2, 4) for s in (0, 1)]
        + [(policy, n, 0, True, 0.6, 2.0) for policy in ("scripted", "random") for n in (2, 4)]
    )
    theta_edges, phi_edges = family_edges(THETA, PHI)
    success_map_figure(success_map(frame, theta_edges, phi_edges), theta_edges, phi_edges, "nominal", tmp_path / "m")
    assert len(kept[0].axes) == 7  # rows PPO, MAPPO, scripted (random left out), columns n; the colour bar
    grid = np.array(kept[0].axes[:6]).reshape(3, 2)
    assert [ax.get_title() for ax in grid[0]] == ["n = 2", "n = 4"]
    assert [ax.get_ylabel().split("\n")[0] for ax in grid[:, 0]] == ["Centralised PPO", "Distributed MAPPO", "Scripted"]
    distance_figure(success_by_distance(frame, distance_edges(THETA, 1.0), 1.0, n_boot=50), "nominal", tmp_path / "d")
    panels = kept[1].axes
    assert [ax.get_title() for ax in panels] == ["n = 2", "n = 4"]
    assert legend_of(panels[0]) == ["Centralised PPO", "Distributed MAPPO", REFERENCE_LABEL]
    assert [line.get_linestyle() for line in panels[0].get_lines() if line.get_label() == REFERENCE_LABEL] == ["--"]
    plt.close("all")


def _workspace_args(lake: Path, out: Path) -> list[str]:
    return [
        "report",
        "workspace",
        "--lake",
        str(lake),
        "--out",
        str(out / "workspace"),
        "--figure",
        str(out / "workspace_success.png"),
        "--distance-figure",
        str(out / "workspace_distance.png"),
        "--n-boot",
        "50",
    ]


@pytest.fixture
def workspace_lake(tmp_path):
    """A sampled-target lake: ppo and mappo (2 trainings each) and the scripted baseline, n = 2,
    the three scenarios, 40 episodes per cell on targets drawn from the family."""
    rng = np.random.default_rng(0)
    lake = tmp_path / "lake"
    for arch, seeds, p in (("ppo", (0, 1), 0.6), ("mappo", (0, 1), 0.8), ("scripted", (0,), 1.0)):
        for seed in seeds:
            for scenario in SCENARIOS:
                table = episodes_table(rng, 40, p, 0.3, scenario)
                theta, phi = rng.uniform(*THETA, 40), rng.uniform(*PHI, 40)
                tip = arc_tip(theta, phi, 1.0)
                settled = np.asarray(table["success"])
                columns = {
                    "target_x": tip[:, 0],
                    "target_y": tip[:, 1],
                    "target_z": tip[:, 2],
                    "target_theta": theta,
                    "target_phi": phi,
                    "settle_step": pa.array(np.full(40, 120), pa.int64(), mask=~settled),
                    "mean_distance": rng.uniform(0.02, 0.3, 40),
                    "within_fraction": np.where(settled, 0.3, 0.0),
                }
                for name, values in columns.items():
                    table = table.append_column(name, pa.array(values) if not isinstance(values, pa.Array) else values)
                cell = {"arch": arch, "n": 2, "seed": seed, "scenario": scenario, "update": 4}
                write_table(lake, EPISODES, cell, "part-0.parquet", table)
    return lake


def test_the_command_on_a_sampled_target_lake(workspace_lake, tmp_path):
    out = tmp_path / "out"
    assert main(_workspace_args(workspace_lake, out)) == 0
    for name in ("workspace.md", "workspace.csv", "workspace_map.csv", "workspace_distance.csv"):
        assert (out / name).stat().st_size > 0
    for name in ("workspace_success.png", "workspace_distance.png"):
        assert (out / name).stat().st_size > 10_000
    table = pl.read_csv(out / "workspace.csv")
    assert sorted(table["arch"].unique()) == ["mappo", "ppo", "scripted"]
    assert sorted(table["scenario"].unique()) == sorted(SCENARIOS)
    text = (out / "workspace.md").read_text()
    for arch in ("ppo", "mappo", "scripted"):
        assert f"| {POLICIES[arch].row} |" in text


def test_a_fixed_target_lake_is_one_line_naming_the_missing_column(synthetic_lake, tmp_path, capsys):
    assert main(_workspace_args(synthetic_lake["lake"], tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "target_x" in err and "sampled" in err
    assert not list(tmp_path.glob("workspace*"))


def test_a_moving_target_config_is_refused_in_one_line(workspace_lake, tmp_path, capsys):
    """A moving target's episode has many targets: binned by its first, it would pass for a map."""
    config = tmp_path / "env.yaml"
    config.write_text("env: {task: {target_mode: moving, success: none}}\n")
    assert main([*_workspace_args(workspace_lake, tmp_path), "--config", str(config)]) == 2
    assert capsys.readouterr().err == (
        f"softarm report: error: --config {config}: env.task.target_mode is moving; the workspace analysis bins "
        "each episode's one target (sampled)\n"
    )
    assert not list(tmp_path.glob("workspace*"))
