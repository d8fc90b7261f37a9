"""Figures with error bars at the extremes of the paper budget: 10,000 of 10,000 episodes succeed, or none."""

import numpy as np
import polars as pl
import pytest

from softarm.cli import main
from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES
from softarm.paper_data import METRIC_LABELS, METRICS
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
                write_table(
                    lake,
                    EPISODES,
                    cell,
                    "part-0.parquet",
                    episodes_table(rng, EPISODES_PER_CELL, request.param, 0.3, scenario),
                )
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


@pytest.fixture
def drawn(monkeypatch):
    """The figures the report functions draw, kept open instead of saved."""
    from softarm.report import figures

    kept = []
    monkeypatch.setattr(figures, "_save", lambda fig, out: kept.append(fig) or out)
    yield kept
    figures.plt.close("all")


def _series(ax):
    """label -> (x, y) of every labelled line and error-bar series of an axes."""
    lines = [(line.get_label(), line) for line in ax.get_lines()]
    lines += [(bars.get_label(), bars.lines[0]) for bars in ax.containers]  # errorbar's data line
    return {
        label: (list(line.get_xdata()), list(line.get_ydata())) for label, line in lines if not label.startswith("_")
    }


def test_metric_vs_n_draws_each_cell_where_the_table_puts_it(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures

    rows = summarise(final_episodes(synthetic_lake["lake"]), n_boot=20)
    figures.metric_vs_n(rows, tmp_path / "m.png")
    [fig] = drawn
    axes = np.array(fig.axes).reshape(4, 3)  # metrics x scenarios
    assert [ax.get_title() for ax in axes[0]] == ["S1 nominal", "S2 disturbance", "S3 actuator failure"]
    assert [ax.get_ylabel() for ax in axes[:, 0]] == [METRIC_LABELS[m] for m in METRICS]
    success = _series(axes[METRICS.index("success_rate"), 0])  # nominal
    assert set(success) == {"Centralised PPO", "Distributed MAPPO", "Random", "Scripted"}
    expected = {
        r["n"]: r["mean"]
        for r in rows
        if (r["scenario"], r["metric"], r["arch"]) == ("nominal", "success_rate", "mappo")
    }
    x, y = success["Distributed MAPPO"]
    assert dict(zip(x, y)) == expected and sorted(expected) == [2, 4, 8]


def test_paper_comparison_shows_ours_beside_the_published_numbers(synthetic_lake, drawn, tmp_path):
    from softarm.paper_data import paper_tables
    from softarm.report import figures

    rows = summarise(final_episodes(synthetic_lake["lake"]), n_boot=20)
    figures.paper_comparison(rows, tmp_path / "p.png")
    [fig] = drawn
    ax = fig.axes[METRICS.index("final_distance")]
    assert ax.get_title() == METRIC_LABELS["final_distance"] and ax.get_xlabel() == "sections n"
    series = _series(ax)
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


def test_training_curves_plot_every_learner_per_n(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures
    from softarm.report.data import read_table

    training = read_table(synthetic_lake["lake"], "training")
    curves = read_table(synthetic_lake["curves"], "episodes")
    figures.training_curves(training, curves, tmp_path / "t.png")
    [fig] = drawn
    axes = np.array(fig.axes).reshape(3, -1)
    assert [ax.get_title() for ax in axes[0]] == [f"n = {n}" for n in sorted(training["n"].unique())]
    assert [ax.get_ylabel() for ax in axes[:, 0]] == ["mean return", "policy entropy", "checkpoint success (%)"]
    for ax in axes.ravel():
        assert set(_series(ax)) == {"Centralised PPO", "Distributed MAPPO"}
    # The return panel's curve is the seed mean of the training table, update by update.
    x, y = _series(axes[0, 0])["Distributed MAPPO"]
    mine = (
        training.filter((training["arch"] == "mappo") & (training["n"] == 2))
        .group_by("update")
        .agg(figures.pl.col("mean_return").mean())
        .sort("update")
    )
    assert x == mine["update"].to_list()
    np.testing.assert_allclose(y, mine["mean_return"].to_numpy(), rtol=1e-12)


def test_training_curves_smooth_each_seed_over_one_percent_of_the_training(drawn, tmp_path):
    from softarm.report import figures

    rng = np.random.default_rng(0)
    updates = np.arange(1, 501)  # 500 updates: a rolling mean of 5
    training = figures.pl.DataFrame(
        [
            {"arch": "ppo", "n": 2, "seed": seed, "update": int(u), "mean_return": float(r), "entropy": 1.0}
            for seed in (0, 1)
            for u, r in zip(updates, rng.normal(seed, 1.0, updates.size))
        ]
    ).with_columns(  # an update in which no episode ended
        mean_return=figures.pl.when((figures.pl.col("seed") == 0) & (figures.pl.col("update") == 10))
        .then(float("nan"))
        .otherwise(figures.pl.col("mean_return"))
    )
    curves = figures.pl.DataFrame(
        {"arch": ["ppo"], "n": [2], "update": [500], "success": [True]}, schema_overrides={"n": figures.pl.Int64}
    )
    figures.training_curves(training.sample(fraction=1.0, shuffle=True, seed=1), curves, tmp_path / "t.png")
    [fig] = drawn
    axes = np.array(fig.axes).reshape(3, -1)
    assert fig._suptitle.get_text().endswith("\nreturn, entropy: trailing mean of 5 updates")
    x, y = _series(axes[0, 0])["Centralised PPO"]
    returns = [training.filter(figures.pl.col("seed") == seed)["mean_return"].to_numpy() for seed in (0, 1)]
    per_seed = [[np.nanmean(r[max(0, i - 4) : i + 1]) for i in range(500)] for r in returns]  # trailing
    assert x == updates.tolist()
    np.testing.assert_allclose(y, np.mean(per_seed, axis=0), rtol=1e-9)
    assert figures.smoothing_window(10_000) == 100 and figures.smoothing_window(300) == 3
    assert figures.smoothing_window(30) == 1


def test_per_seed_figure_has_one_point_per_training(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures
    from softarm.report.tables import per_seed

    rows = per_seed(final_episodes(synthetic_lake["lake"]))
    figures.per_seed(rows, tmp_path / "s.png")
    [fig] = drawn
    assert [ax.get_title() for ax in fig.axes] == ["S1 nominal", "S2 disturbance", "S3 actuator failure"]
    nominal = fig.axes[0]
    points = np.concatenate([c.get_offsets() for c in nominal.collections])
    expected = sorted(r["success_rate"] for r in rows if r["scenario"] == "nominal")
    assert sorted(points[:, 1]) == pytest.approx(expected)
    assert [t.get_text() for t in nominal.get_legend().get_texts()] == ["Centralised PPO", "Distributed MAPPO"]


def test_seed_band_of_one_seed_is_the_curve_itself():
    from softarm.report.figures import _seed_band

    frame = pl.DataFrame({"update": [3, 1, 2], "mean_return": [0.3, 0.1, 0.2]})
    updates, means, lows, highs = _seed_band(frame, "mean_return")
    assert updates.tolist() == [1, 2, 3] and means.tolist() == lows.tolist() == highs.tolist() == [0.1, 0.2, 0.3]


def _grid(fig, rows):
    """The figure's axes as (rows, columns), in the order plt.subplots made them."""
    return np.array(fig.axes).reshape(rows, -1)


def _assert_rows_share_y(grid):
    """Within each row every panel is joined to the first and has its y-limits; rows are not joined."""
    for row in grid:
        for ax in row[1:]:
            assert row[0].get_shared_y_axes().joined(row[0], ax)
            assert ax.get_ylim() == row[0].get_ylim()
    for upper, lower in zip(grid[:-1, 0], grid[1:, 0]):
        assert not upper.get_shared_y_axes().joined(upper, lower)  # each row keeps its own units


def _bands(ax):
    """The filled bands (fill_between's PolyCollections) of an axes."""
    from matplotlib.collections import PolyCollection

    return [c for c in ax.collections if isinstance(c, PolyCollection)]


def _curves(synthetic_lake, seeds=(0, 1)):
    from softarm.report.data import read_table

    training = read_table(synthetic_lake["lake"], "training").filter(pl.col("seed").is_in(seeds))
    curves = read_table(synthetic_lake["curves"], "episodes").filter(pl.col("seed").is_in(seeds))
    return training, curves


def _scores(synthetic_lake, seeds=(0, 1)):
    from softarm.report.sample_efficiency import checkpoint_scores

    return checkpoint_scores(*_curves(synthetic_lake, seeds)[::-1])


def test_training_curves_rows_share_their_y_axis(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures

    figures.training_curves(*_curves(synthetic_lake), tmp_path / "t.png")
    [fig] = drawn
    grid = _grid(fig, 3)
    _assert_rows_share_y(grid)
    assert grid[2, 0].get_ylim() == (-3, 103)


def test_metric_vs_n_rows_share_their_y_axis(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures

    figures.metric_vs_n(summarise(final_episodes(synthetic_lake["lake"]), n_boot=20), tmp_path / "m.png")
    [fig] = drawn
    _assert_rows_share_y(_grid(fig, len(METRICS)))


def test_sample_efficiency_rows_share_their_y_axis(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures

    figures.sample_efficiency_figure(_scores(synthetic_lake), 0.9, tmp_path / "s.png")
    [fig] = drawn
    grid = _grid(fig, 2)
    _assert_rows_share_y(grid)
    assert grid[0, 0].get_ylim() == (-3, 103)


def test_performance_profiles_rows_share_their_y_axis(drawn, tmp_path):
    from softarm.report import figures

    taus = {"success_rate": np.linspace(0, 1, 5), "final_distance": np.linspace(0, 0.5, 5)}
    profile = np.linspace(1, 0, 5)
    profiles = {
        (scenario, metric): {"ppo": (profile, profile - 0.1, profile + 0.1), "mappo": (profile**2, profile, profile)}
        for scenario in ("nominal", "disturbance")
        for metric in taus
    }
    figures.performance_profiles_figure(profiles, taus, tmp_path / "p.png")
    [fig] = drawn
    _assert_rows_share_y(_grid(fig, 2))


def test_one_row_figures_share_their_y_axis(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures
    from softarm.report.tables import improvement, per_seed

    episodes = final_episodes(synthetic_lake["lake"])
    figures.per_seed(per_seed(episodes), tmp_path / "s.png")
    figures.improvement(improvement(episodes, n_boot=20)[0], tmp_path / "i.png")
    rows = pl.DataFrame(
        [
            {"arch": arch, "n": n, "seed": 0, "update": u, "dim": d, "log_std": float(n * d - u), "p_saturated": 0.0}
            for arch in ("ppo", "mappo")
            for n in (2, 4)
            for u in (0, 5)
            for d in range(n)
        ]
    )
    figures.log_std_figure(rows, tmp_path / "l.png")
    for fig in drawn:
        _assert_rows_share_y(_grid(fig, 1))


def test_settling_time_shares_on_a_fixed_percent_scale(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures

    figures.settling_time(final_episodes(synthetic_lake["lake"]), 0.01, tmp_path / "s.png")
    [fig] = drawn
    time, share = fig.axes
    assert share.get_ylim() == (-3, 103)  # seconds and % are two quantities: two y-axes
    assert not time.get_shared_y_axes().joined(time, share)


@pytest.mark.parametrize("seeds", [(0,), (0, 1)], ids=["one seed", "two seeds"])
def test_training_curves_draw_seed_bands_only_between_several_trainings(synthetic_lake, drawn, tmp_path, seeds):
    from softarm.report import figures

    figures.training_curves(*_curves(synthetic_lake, seeds), tmp_path / "t.png")
    [fig] = drawn
    grid = _grid(fig, 3)
    title = fig._suptitle.get_text()
    bands = [len(_bands(ax)) for ax in grid[:2].ravel()]  # return and entropy
    if len(seeds) == 1:
        assert bands == [0] * len(bands)
        assert "one training per cell: no band between trainings" in title and "over seeds" not in title
    else:
        assert bands == [2] * len(bands)  # one per learner
        assert "bands: 95 % CI over 2 seeds" in title and "no band" not in title
    assert all(len(_bands(ax)) == 2 for ax in grid[2])  # success: Wilson over episodes, either way
    assert "Wilson 95 % over the pooled episodes" in title


@pytest.mark.parametrize("seeds", [(0,), (0, 1)], ids=["one seed", "two seeds"])
def test_sample_efficiency_draws_seed_bands_only_between_several_trainings(synthetic_lake, drawn, tmp_path, seeds):
    from softarm.report import figures

    figures.sample_efficiency_figure(_scores(synthetic_lake, seeds), 0.9, tmp_path / "s.png")
    [fig] = drawn
    bands = {len(_bands(ax)) for ax in fig.axes}
    title = fig._suptitle.get_text()
    if len(seeds) == 1:
        assert bands == {0} and "one training per cell: no band between trainings" in title
    else:
        assert bands == {2} and "bands: 95 % CI over 2 seeds" in title


def test_seed_band_note_says_how_many_seeds():
    from softarm.report.figures import seed_band_note

    assert seed_band_note([]) == seed_band_note([1, 1]) == "one training per cell: no band between trainings"
    assert seed_band_note([3, 3]) == "bands: 95 % CI over 3 seeds"
    assert seed_band_note([2, 5]) == "bands: 95 % CI over 2-5 seeds"
    assert seed_band_note([1, 3]) == "bands: 95 % CI over 3 seeds; none where a cell has one training"


def _legend(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


@pytest.mark.parametrize("archs", [("ppo", "mappo"), ("mappo",)])
def test_training_cost_legend_lists_only_the_archs_run(synthetic_lake, drawn, tmp_path, archs):
    from matplotlib.patches import Rectangle

    from softarm.report import figures
    from softarm.report.tables import training_cost

    rows = [r for r in training_cost(synthetic_lake["summaries"], synthetic_lake["benchmarks"]) if r["arch"] in archs]
    figures.training_cost(rows, tmp_path / "c.png")
    [fig] = drawn
    assert _legend(fig.axes[0]) == [figures.LABELS[a] for a in archs]
    ns = sorted({r["n"] for r in rows})
    for ax in fig.axes:
        bars = [p for p in ax.patches if isinstance(p, Rectangle)]
        assert len(bars) == len(archs) * len(ns)  # no empty series of learners not run
        centres = sorted(b.get_x() + b.get_width() / 2 for b in bars)
        assert np.mean(centres) == pytest.approx(np.mean(range(len(ns))))  # the bars of an n centred on it


def _reference_lines(ax):
    from softarm.report.figures import REFERENCE_LABEL

    return [line for line in ax.get_lines() if line.get_label() == REFERENCE_LABEL]


def test_training_curves_draw_the_scripted_reference_when_given(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures

    episodes = final_episodes(synthetic_lake["lake"])
    figures.training_curves(*_curves(synthetic_lake), tmp_path / "t.png", scripted=episodes)
    figures.training_curves(*_curves(synthetic_lake), tmp_path / "u.png")
    with_reference, without = (_grid(fig, 3) for fig in drawn)
    scripted = episodes.filter((pl.col("arch") == "scripted") & (pl.col("scenario") == "nominal"))
    for ax, n in zip(with_reference[2], sorted(scripted["n"].unique())):
        [line] = _reference_lines(ax)
        expected = 100 * scripted.filter(pl.col("n") == n)["success"].mean()
        assert list(line.get_ydata()) == pytest.approx([expected, expected]) and line.get_linestyle() == "--"
    assert "Scripted (reference)" in _legend(with_reference[2, 0])
    assert not any(_reference_lines(ax) for ax in with_reference[:2].ravel())
    assert not any(_reference_lines(ax) for ax in without.ravel())
    assert "scripted" not in drawn[1]._suptitle.get_text()


def test_training_curves_command_passes_the_lakes_scripted_episodes(synthetic_lake, drawn, tmp_path):
    import shutil

    base = ["report", "figure", "--which", "training-curves", "--curves", str(synthetic_lake["curves"])]
    assert main([*base, "--lake", str(synthetic_lake["lake"]), "--out", str(tmp_path / "a.png")]) == 0
    # A lake of training metrics only (no episodes table), and one restricted to the learners.
    bare = tmp_path / "bare"
    shutil.copytree(synthetic_lake["lake"] / "training", bare / "training")
    assert main([*base, "--lake", str(bare), "--out", str(tmp_path / "b.png")]) == 0
    learners = ["--archs", "ppo", "mappo"]
    assert main([*base, "--lake", str(synthetic_lake["lake"]), *learners, "--out", str(tmp_path / "c.png")]) == 0
    found, none, restricted = ([len(_reference_lines(ax)) for ax in _grid(fig, 3)[2]] for fig in drawn)
    assert found == [1, 1, 1] and none == restricted == [0, 0, 0]


def test_per_seed_draws_the_scripted_reference_when_given(synthetic_lake, drawn, tmp_path):
    from softarm.report import figures
    from softarm.report.tables import per_seed

    episodes = final_episodes(synthetic_lake["lake"])
    reference = figures.scripted_reference(episodes)
    assert set(reference) == {(s, n) for s in ("nominal", "disturbance", "actuator_failure") for n in (2, 4, 8)}
    figures.per_seed(per_seed(episodes), tmp_path / "s.png", reference=reference)
    [fig] = drawn
    for ax, scenario in zip(fig.axes, ("nominal", "disturbance", "actuator_failure")):
        lines = [line for line in ax.get_lines() if line.get_color() == figures.COLORS["scripted"]]
        assert [list(line.get_ydata()) for line in lines] == [[reference[(scenario, n)]] * 2 for n in (2, 4, 8)]
        assert [np.mean(line.get_xdata()) for line in lines] == pytest.approx([0, 1, 2])  # over each n's strips
    assert _legend(fig.axes[0]) == ["Centralised PPO", "Distributed MAPPO", "Scripted (reference)"]
    assert figures.scripted_reference(episodes.filter(pl.col("arch") != "scripted")) == {}
