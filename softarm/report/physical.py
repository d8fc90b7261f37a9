"""The arm itself: the rod at successive times of an episode (Fig. 3a), and how long it takes to
settle after Scenario 2's mid-span impulse."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.config import ARCHS, BASELINES
from softarm.report.data import seed_groups
from softarm.report.labels import POLICIES, legend
from softarm.report.plotting import error_bars, save_figure
from softarm.stats import bootstrap_ci, wilson_interval


def snapshot_steps(steps: pl.DataFrame, n: int) -> pl.DataFrame:
    """The learners' nominal steps at ``n`` (else at the largest n there is) of their last update."""
    steps = steps.filter((pl.col("scenario") == "nominal") & pl.col("arch").is_in(ARCHS))
    available = sorted(set(steps["n"].to_list()))
    if not available:
        raise ValueError("the lake's steps table holds no nominal episode of ppo or mappo")
    at_n = steps.filter(pl.col("n") == (n if n in available else max(available)))
    return at_n.filter(pl.col("update") == at_n["update"].max())


def snapshots(steps: pl.DataFrame, target: tuple[float, float, float], out: Path, frames: int = 6) -> Path:
    """Fig. 3a: the rod at successive times, the tip path and the target, one panel per policy."""
    episodes = steps.sort(["arch", "n", "seed", "episode"]).unique(["arch"], keep="first", maintain_order=True)
    keys = [(r["arch"], r["n"], r["seed"], r["episode"]) for r in episodes.iter_rows(named=True)]
    fig = plt.figure(figsize=(5 * len(keys), 4.5))
    for k, (arch, n, seed, episode) in enumerate(keys):
        ep = steps.filter(
            (pl.col("arch") == arch) & (pl.col("n") == n) & (pl.col("seed") == seed) & (pl.col("episode") == episode)
        ).sort("step")
        ax = fig.add_subplot(1, len(keys), k + 1, projection="3d")
        picks = np.unique(np.linspace(0, ep.height - 1, frames).round().astype(int))
        cmap = plt.get_cmap("Blues")
        for idx, row in enumerate(ep[picks.tolist()].iter_rows(named=True)):
            nodes = np.asarray(row["nodes"]).reshape(-1, 3)
            ax.plot(
                nodes[:, 0],
                nodes[:, 1],
                nodes[:, 2],
                color=cmap(0.35 + 0.65 * idx / max(1, len(picks) - 1)),
                lw=2,
                label=f"t = {row['time_s']:.2f} s",
            )
        ax.plot(ep["tip_x"], ep["tip_y"], ep["tip_z"], "k--", lw=1, label="tip path")
        ax.scatter(*target, marker="*", s=150, color="red", label="target")
        ax.set_title(f"{legend(arch)}, n = {n}")
        ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    return save_figure(fig, out)


def settling_time(episodes: pl.DataFrame, control_dt: float, out: Path) -> Path:
    """Scenario 2: settling time after the impulse vs n (episodes that settle; 95 % CI) and share settled."""
    disturbed = episodes.filter(pl.col("scenario") == "disturbance")
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for arch in (*ARCHS, *reversed(BASELINES)):
        part = disturbed.filter(pl.col("arch") == arch)
        xs, ms, lows, highs, shares, share_lows, share_highs = [], [], [], [], [], [], []
        for (n,), cell in sorted(part.group_by(["n"]), key=lambda kv: kv[0]):
            settled = cell.filter(pl.col("settling_time").is_not_null())
            k, t = settled.height, cell.height
            low, high = (float(v) for v in wilson_interval(k, t))
            shares.append(100 * k / t), share_lows.append(100 * low), share_highs.append(100 * high)
            xs.append(n)
            if settled.is_empty():
                ms.append(np.nan), lows.append(np.nan), highs.append(np.nan)
                continue
            # In seed order: the bootstrap draws seeds by position, so their order is part of its seed.
            groups = [steps * control_dt for steps in seed_groups(settled, "settling_time")]
            m, lo, hi = bootstrap_ci(groups, n_boot=500)
            ms.append(m), lows.append(lo), highs.append(hi)
        if not xs:
            continue
        line = "-" if arch in ARCHS else "--"
        style = {"marker": "o", "capsize": 3, "color": POLICIES[arch].colour, "linestyle": line}
        ax.errorbar(xs, ms, yerr=error_bars(ms, lows, highs), label=POLICIES[arch].legend, **style)
        ax2.errorbar(xs, shares, yerr=error_bars(shares, share_lows, share_highs), **style)
    ax.set_xlabel("sections n"), ax.set_ylabel("settling time after impulse [s]")
    ax2.set_xlabel("sections n"), ax2.set_ylabel("episodes that settle (%)")
    ax2.set_ylim(-3, 103)
    ax.legend(fontsize=8)
    fig.suptitle("Scenario 2: recovery from the mid-span impulse (95 % CI)")
    return save_figure(fig, out)
