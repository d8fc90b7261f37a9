"""A small synthetic lake written through softarm.lake.io, so it has the real schema; the extremes
of the paper budget; and what the figure tests read off a drawn figure."""

from __future__ import annotations

import json

import matplotlib.pyplot as plt
import numpy as np
import polars as pl
import pyarrow as pa
import pytest

from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES, STEPS, TRAINING
from softarm.report.data import read_table
from softarm.report.labels import REFERENCE_LABEL

NS = (2, 4, 8)
SCENARIOS = ("nominal", "disturbance", "actuator_failure")


def steps_to_level_rows(steps: dict[tuple[str, int], list[float | None]]) -> pl.DataFrame:
    """Rows of ``sample_efficiency.steps_to_level``: (arch, n) -> each seed's env steps to the level
    (None: censored), a budget of 100."""
    rows = [
        {"arch": arch, "n": n, "seed": seed, "steps_to_level": value, "budget_steps": 100}
        for (arch, n), values in steps.items()
        for seed, value in enumerate(values)
    ]
    return pl.DataFrame(rows, schema_overrides={"steps_to_level": pl.Float64})


def episodes_table(rng, count, p_success, distance, scenario):
    success = rng.random(count) < p_success
    length = np.where(success, rng.integers(60, 400, count), 1000)
    settling = np.where(success & (length > 30), length - 30, -1) if scenario == "disturbance" else None
    mask = None if settling is None else settling < 0
    return pa.table(
        {
            "episode": pa.array(np.arange(count), pa.int64()),
            "eval_seed": pa.array(np.zeros(count, dtype=np.int64)),
            "deterministic": pa.array(np.zeros(count, dtype=bool)),
            "success": pa.array(success),
            "unstable": pa.array(np.zeros(count, dtype=bool)),
            "truncated": pa.array(~success),
            "episode_length": pa.array(length.astype(np.int64)),
            "final_distance": pa.array(np.where(success, 0.029, distance + 0.05 * rng.random(count))),
            "min_distance": pa.array(np.full(count, 0.02)),
            "mean_action_magnitude": pa.array(30 + 3 * rng.random(count)),
            "return": pa.array(rng.normal(size=count)),
            "onset_step": pa.array(
                np.full(count, 30 if settling is not None else 0), pa.int64(), mask=np.full(count, settling is None)
            ),
            "settling_time": pa.array(
                np.zeros(count, dtype=np.int64) if settling is None else settling,
                pa.int64(),
                mask=np.ones(count, dtype=bool) if mask is None else mask,
            ),
            "failed_actuator": pa.array(np.zeros(count, dtype=np.int64), pa.int64(), mask=np.ones(count, dtype=bool)),
            "failure_step": pa.array(np.zeros(count, dtype=np.int64), pa.int64(), mask=np.ones(count, dtype=bool)),
            "saturation": pa.array(0.5 * rng.random(count)),
        }
    )


def steps_table(steps=20):
    t = np.arange(steps)
    nodes = [list(np.column_stack([np.linspace(0, 1, 13), np.full(13, 0.01 * s), np.zeros(13)]).ravel()) for s in t]
    return pa.table(
        {
            "episode": pa.array(np.zeros(steps, dtype=np.int64)),
            "eval_seed": pa.array(np.zeros(steps, dtype=np.int64)),
            "deterministic": pa.array(np.zeros(steps, dtype=bool)),
            "step": pa.array(t.astype(np.int64)),
            "time_s": pa.array(t * 2e-3),
            "tip_x": pa.array(np.ones(steps)),
            "tip_y": pa.array(0.01 * t),
            "tip_z": pa.array(np.zeros(steps)),
            "distance": pa.array(np.linspace(0.5, 0.1, steps)),
            "reward": pa.array(np.zeros(steps)),
            "action_magnitude": pa.array(np.ones(steps)),
            "forces": pa.array([[0.0, 1.0]] * steps, pa.list_(pa.float64())),
            "nodes": pa.array(nodes, pa.list_(pa.float64())),
        }
    )


def training_table(rng, updates):
    u = np.arange(1, updates + 1)
    cols = {"update": pa.array(u.astype(np.int64)), "env_steps": pa.array((u * 1000).astype(np.int64))}
    for name in TRAINING.schema.names:
        if name not in cols:  # every metric of an update, noise
            cols[name] = pa.array(rng.normal(size=updates))
    return pa.table(cols)


@pytest.fixture(scope="session")
def synthetic_lake(tmp_path_factory):
    """Lake + curves lake: ppo wins at n=2, mappo at n>=4; 2 seeds, 200 episodes per cell."""
    root = tmp_path_factory.mktemp("lake")
    lake, curves = root / "lake", root / "curves"
    rng = np.random.default_rng(0)
    for arch in ("ppo", "mappo"):
        for n in NS:
            p = {("ppo", 2): 0.7, ("mappo", 2): 0.2}.get((arch, n), 0.95 if arch == "mappo" else 0.3)
            for seed in (0, 1):
                for scenario in SCENARIOS:
                    cell = {"arch": arch, "n": n, "seed": seed, "scenario": scenario, "update": 4}
                    write_table(
                        lake,
                        EPISODES,
                        cell,
                        "part-0.parquet",
                        episodes_table(rng, 200, p, 0.3 if arch == "ppo" else 0.4, scenario),
                    )
                    write_table(lake, STEPS, cell, "part-0.parquet", steps_table())
                write_table(
                    lake, TRAINING, {"arch": arch, "n": n, "seed": seed}, "part-0.parquet", training_table(rng, 4)
                )
                for update in (2, 4):
                    cell = {"arch": arch, "n": n, "seed": seed, "scenario": "nominal", "update": update}
                    write_table(
                        curves,
                        EPISODES,
                        cell,
                        "part-0.parquet",
                        episodes_table(rng, 20, p * update / 4, 0.3, "nominal"),
                    )
    for policy in ("random", "scripted"):
        for n in NS:
            for scenario in SCENARIOS:
                cell = {"arch": policy, "n": n, "seed": 0, "scenario": scenario, "update": 0}
                write_table(
                    lake,
                    EPISODES,
                    cell,
                    "part-0.parquet",
                    episodes_table(rng, 100, 0.0 if policy == "random" else 0.5, 0.6, scenario),
                )
    runs = root / "runs"
    summaries, benchmarks = [], []
    for arch in ("ppo", "mappo"):
        for n in NS:
            run = runs / f"{arch}_{n}"
            run.mkdir(parents=True)
            (run / "train_summary.json").write_text(
                json.dumps(
                    {
                        "arch": arch,
                        "n": n,
                        "seed": 0,
                        "budget": "smoke",
                        "updates": 4,
                        "env_steps": 4000,
                        "wall_time_s": 10.0 + n,
                        "env_steps_per_s": 400.0,
                        "samples_per_s": 400.0 * (n if arch == "mappo" else 1),
                    }
                )
            )
            (run / "bench.tsv").write_text(
                "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
                f"{12.5 + n}\t0:00:12\t512.0\t900\t400\t420\t0\t1\t90\t11.0\n"
            )
            summaries.append(run / "train_summary.json")
            benchmarks.append(run / "bench.tsv")
    return {"lake": lake, "curves": curves, "summaries": summaries, "benchmarks": benchmarks}


EPISODES_PER_CELL = 10_000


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


@pytest.fixture
def drawn(monkeypatch):
    """The figures the report functions draw, kept open instead of saved."""
    import importlib

    analyses = ("aggregate", "compare", "exploration", "improvement", "physical")
    analyses += ("sample_efficiency", "scenario_tables", "seeds", "training")
    kept = []
    for name in analyses:
        module = importlib.import_module(f"softarm.report.{name}")
        monkeypatch.setattr(module, "save_figure", lambda fig, out: kept.append(fig) or out)
    yield kept
    plt.close("all")


def series_of(ax):
    """label -> (x, y) of every labelled line and error-bar series of an axes."""
    lines = [(line.get_label(), line) for line in ax.get_lines()]
    lines += [(bars.get_label(), bars.lines[0]) for bars in ax.containers]  # errorbar's data line
    return {
        label: (list(line.get_xdata()), list(line.get_ydata())) for label, line in lines if not label.startswith("_")
    }


def axes_grid(fig, rows):
    """The figure's axes as (rows, columns), in the order plt.subplots made them."""
    return np.array(fig.axes).reshape(rows, -1)


def assert_rows_share_y(grid):
    """Within each row every panel is joined to the first and has its y-limits; rows are not joined."""
    for row in grid:
        for ax in row[1:]:
            assert row[0].get_shared_y_axes().joined(row[0], ax)
            assert ax.get_ylim() == row[0].get_ylim()
    for upper, lower in zip(grid[:-1, 0], grid[1:, 0]):
        assert not upper.get_shared_y_axes().joined(upper, lower)  # each row keeps its own units


def bands_of(ax):
    """The filled bands (fill_between's PolyCollections) of an axes."""
    from matplotlib.collections import PolyCollection

    return [c for c in ax.collections if isinstance(c, PolyCollection)]


def lakes_of_seeds(synthetic_lake, seeds=(0, 1)):

    training = read_table(synthetic_lake["lake"], "training").filter(pl.col("seed").is_in(seeds))
    curves = read_table(synthetic_lake["curves"], "episodes").filter(pl.col("seed").is_in(seeds))
    return training, curves


def scores_of_seeds(synthetic_lake, seeds=(0, 1)):
    from softarm.report.sample_efficiency import checkpoint_scores

    return checkpoint_scores(*lakes_of_seeds(synthetic_lake, seeds)[::-1])


def legend_of(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def reference_lines(ax):

    return [line for line in ax.get_lines() if line.get_label() == REFERENCE_LABEL]
