"""softarm.report.training: the training curves and the training cost."""

import csv
import shutil

import numpy as np
import polars as pl
import pytest

from softarm.cli import main
from softarm.report.data import final_episodes, read_table
from softarm.report.labels import POLICIES
from softarm.report.training import smoothing_window, training_cost, training_cost_figure, training_curves
from tests.report.conftest import (
    assert_rows_share_y,
    axes_grid,
    bands_of,
    lakes_of_seeds,
    legend_of,
    reference_lines,
    series_of,
)


def test_training_curves_plot_every_learner_per_n(synthetic_lake, drawn, tmp_path):

    training = read_table(synthetic_lake["lake"], "training")
    curves = read_table(synthetic_lake["curves"], "episodes")
    training_curves(training, curves, tmp_path / "t.png")
    [fig] = drawn
    axes = np.array(fig.axes).reshape(3, -1)
    assert [ax.get_title() for ax in axes[0]] == [f"n = {n}" for n in sorted(training["n"].unique())]
    assert [ax.get_ylabel() for ax in axes[:, 0]] == ["mean return", "policy entropy", "checkpoint success (%)"]
    for ax in axes.ravel():
        assert set(series_of(ax)) == {"Centralised PPO", "Distributed MAPPO"}
    # The return panel's curve is the seed mean of the training table, update by update.
    x, y = series_of(axes[0, 0])["Distributed MAPPO"]
    mine = (
        training.filter((training["arch"] == "mappo") & (training["n"] == 2))
        .group_by("update")
        .agg(pl.col("mean_return").mean())
        .sort("update")
    )
    assert x == mine["update"].to_list()
    np.testing.assert_allclose(y, mine["mean_return"].to_numpy(), rtol=1e-12)


def test_training_curves_smooth_each_seed_over_one_percent_of_the_training(drawn, tmp_path):

    rng = np.random.default_rng(0)
    updates = np.arange(1, 501)  # 500 updates: a rolling mean of 5
    training = pl.DataFrame(
        [
            {"arch": "ppo", "n": 2, "seed": seed, "update": int(u), "mean_return": float(r), "entropy": 1.0}
            for seed in (0, 1)
            for u, r in zip(updates, rng.normal(seed, 1.0, updates.size))
        ]
    ).with_columns(  # an update in which no episode ended
        mean_return=pl.when((pl.col("seed") == 0) & (pl.col("update") == 10))
        .then(float("nan"))
        .otherwise(pl.col("mean_return"))
    )
    curves = pl.DataFrame(
        {"arch": ["ppo"], "n": [2], "update": [500], "success": [True]}, schema_overrides={"n": pl.Int64}
    )
    training_curves(training.sample(fraction=1.0, shuffle=True, seed=1), curves, tmp_path / "t.png")
    [fig] = drawn
    axes = np.array(fig.axes).reshape(3, -1)
    assert fig._suptitle.get_text().endswith("\nreturn, entropy: trailing mean of 5 updates")
    x, y = series_of(axes[0, 0])["Centralised PPO"]
    returns = [training.filter(pl.col("seed") == seed)["mean_return"].to_numpy() for seed in (0, 1)]
    per_seed = [[np.nanmean(r[max(0, i - 4) : i + 1]) for i in range(500)] for r in returns]  # trailing
    assert x == updates.tolist()
    np.testing.assert_allclose(y, np.mean(per_seed, axis=0), rtol=1e-9)
    assert smoothing_window(10_000) == 100 and smoothing_window(300) == 3
    assert smoothing_window(30) == 1


def test_training_curves_rows_share_their_y_axis(synthetic_lake, drawn, tmp_path):

    training_curves(*lakes_of_seeds(synthetic_lake), tmp_path / "t.png")
    [fig] = drawn
    grid = axes_grid(fig, 3)
    assert_rows_share_y(grid)
    assert grid[2, 0].get_ylim() == (-3, 103)


@pytest.mark.parametrize("seeds", [(0,), (0, 1)], ids=["one seed", "two seeds"])
def test_training_curves_draw_seed_bands_only_between_several_trainings(synthetic_lake, drawn, tmp_path, seeds):

    training_curves(*lakes_of_seeds(synthetic_lake, seeds), tmp_path / "t.png")
    [fig] = drawn
    grid = axes_grid(fig, 3)
    title = fig._suptitle.get_text()
    bands = [len(bands_of(ax)) for ax in grid[:2].ravel()]  # return and entropy
    if len(seeds) == 1:
        assert bands == [0] * len(bands)
        assert "one training per cell: no band between trainings" in title and "over seeds" not in title
    else:
        assert bands == [2] * len(bands)  # one per learner
        assert "bands: 95 % CI over 2 seeds" in title and "no band" not in title
    assert all(len(bands_of(ax)) == 2 for ax in grid[2])  # success: Wilson over episodes, either way
    assert "Wilson 95 % over the pooled episodes" in title


def test_training_curves_draw_the_scripted_reference_when_given(synthetic_lake, drawn, tmp_path):

    episodes = final_episodes(synthetic_lake["lake"])
    training_curves(*lakes_of_seeds(synthetic_lake), tmp_path / "t.png", scripted=episodes)
    training_curves(*lakes_of_seeds(synthetic_lake), tmp_path / "u.png")
    with_reference, without = (axes_grid(fig, 3) for fig in drawn)
    scripted = episodes.filter((pl.col("arch") == "scripted") & (pl.col("scenario") == "nominal"))
    for ax, n in zip(with_reference[2], sorted(scripted["n"].unique())):
        [line] = reference_lines(ax)
        expected = 100 * scripted.filter(pl.col("n") == n)["success"].mean()
        assert list(line.get_ydata()) == pytest.approx([expected, expected]) and line.get_linestyle() == "--"
    assert "Scripted (reference)" in legend_of(with_reference[2, 0])
    assert not any(reference_lines(ax) for ax in with_reference[:2].ravel())
    assert not any(reference_lines(ax) for ax in without.ravel())
    assert "scripted" not in drawn[1]._suptitle.get_text()


def test_training_curves_command_passes_the_lakes_scripted_episodes(synthetic_lake, drawn, tmp_path):

    base = ["report", "training-curves", "--curves", str(synthetic_lake["curves"])]
    assert main([*base, "--lake", str(synthetic_lake["lake"]), "--figure", str(tmp_path / "a.png")]) == 0
    # A lake of training metrics only (no episodes table), and one restricted to the learners.
    bare = tmp_path / "bare"
    shutil.copytree(synthetic_lake["lake"] / "training", bare / "training")
    assert main([*base, "--lake", str(bare), "--figure", str(tmp_path / "b.png")]) == 0
    learners = ["--archs", "ppo", "mappo"]
    assert main([*base, "--lake", str(synthetic_lake["lake"]), *learners, "--figure", str(tmp_path / "c.png")]) == 0
    found, none, restricted = ([len(reference_lines(ax)) for ax in axes_grid(fig, 3)[2]] for fig in drawn)
    assert found == [1, 1, 1] and none == restricted == [0, 0, 0]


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


@pytest.mark.parametrize("archs", [("ppo", "mappo"), ("mappo",)])
def test_training_cost_legend_lists_only_the_archs_run(synthetic_lake, drawn, tmp_path, archs):
    from matplotlib.patches import Rectangle

    rows = [r for r in training_cost(synthetic_lake["summaries"], synthetic_lake["benchmarks"]) if r["arch"] in archs]
    training_cost_figure(rows, tmp_path / "c.png")
    [fig] = drawn
    assert legend_of(fig.axes[0]) == [POLICIES[a].legend for a in archs]
    ns = sorted({r["n"] for r in rows})
    for ax in fig.axes:
        bars = [p for p in ax.patches if isinstance(p, Rectangle)]
        assert len(bars) == len(archs) * len(ns)  # no empty series of learners not run
        centres = sorted(b.get_x() + b.get_width() / 2 for b in bars)
        assert np.mean(centres) == pytest.approx(np.mean(range(len(ns))))  # the bars of an n centred on it


BENCH_HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
HOSTILE_COST = [
    ("summary a list", "summary", "[1, 2]", "train summary {path} holds a JSON list, not a mapping"),  # a TypeError
    ("summary without n", "summary", '{"arch": "ppo"}', "train summary {path} has no 'n'"),  # a KeyError
    ("summary not JSON", "summary", "{truncated", "train summary {path} is not JSON (Expecting"),
    ("summary n a name", "summary", None, "train summary {path}: n is 'two', not a number"),
    (
        "benchmark text",
        "benchmark",
        f"{BENCH_HEADER}abc\t0:00:12\t512\t0\t0\t0\t0\t0\t0\t11\n",
        "benchmark file {path}: s is 'abc'",
    ),
    (
        "benchmark inf",
        "benchmark",
        f"{BENCH_HEADER}12\t0:00:12\tinf\t0\t0\t0\t0\t0\t0\t11\n",
        "benchmark file {path}: max_rss is",
    ),
    (
        "benchmark short",
        "benchmark",
        f"{BENCH_HEADER}12\t0:00:12\n",
        "benchmark file {path}: its last line has 2 values for 10",
    ),
]


@pytest.mark.parametrize(("part", "text", "error"), [r[1:] for r in HOSTILE_COST], ids=[r[0] for r in HOSTILE_COST])
def test_training_cost_refuses_a_damaged_file_naming_it(synthetic_lake, tmp_path, capsys, part, text, error):
    """Read as NaN or raised from deep inside, these once passed silently or gave a traceback."""
    summary, benchmark = tmp_path / "train_summary.json", tmp_path / "bench.tsv"
    shutil.copy(synthetic_lake["summaries"][0], summary)
    shutil.copy(synthetic_lake["benchmarks"][0], benchmark)
    path = summary if part == "summary" else benchmark
    if text is None:
        text = summary.read_text().replace('"n": 2', '"n": "two"').replace('"n": 4', '"n": "two"')
    path.write_text(text)
    argv = ["report", "training-cost", "--summaries", str(summary), "--benchmarks", str(benchmark)]
    assert main([*argv, "--out", str(tmp_path / "c"), "--figure", str(tmp_path / "c.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"softarm report: error: {error.format(path=path)}") and len(err.splitlines()) == 1, err
    assert not (tmp_path / "c.csv").exists()


def test_an_unmeasured_benchmark_value_is_nan(tmp_path):
    """Snakemake writes NA where it measured nothing (a job too short for its RSS sampler)."""
    from softarm.report.training import read_benchmark

    path = tmp_path / "bench.tsv"
    path.write_text(f"{BENCH_HEADER}12.5\t0:00:12\tNA\tNA\tNA\tNA\tNA\tNA\tNA\t11\n")
    bench = read_benchmark(path)
    assert bench["s"] == 12.5 and np.isnan(bench["max_rss"]) and bench["cpu_time"] == 11.0
