"""How a policy's exploration noise evolves: the log-std of every action dimension at every
checkpoint of a training (the learners' Gaussian has a state-independent log-std per dimension).

Read from the checkpoints, which hold the weights, so any finished or running training can be
examined after the fact: PPO's log-std is [1, 3n], MAPPO's and the ablations' [n, 3] (agent i
owns row i); dimension d of the rows is column d of the joint action (the env's layout).
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCHS
from softarm.evaluation.runner import SATURATED
from softarm.report.labels import POLICIES
from softarm.report.plotting import save_figure
from softarm.rl.checkpoint import load_checkpoint
from softarm.rl.rundir import RunDir

SATURATION_U = float(np.arctanh(SATURATED))
"""|u| past which the force f_max tanh(u) counts as saturated (the evaluation's threshold)."""


def log_std_rows(runs: list[Path]) -> pl.DataFrame:
    """One row per (run, checkpoint, action dimension): arch, n, seed, update, dim, log_std, and
    p_saturated, the chance that noise alone pushes a zero-mean action past SATURATION_U."""
    from scipy.stats import norm

    rows = []
    for folder in runs:
        checkpoints = RunDir(folder).checkpoints()
        if not checkpoints:
            raise FileNotFoundError(f"--runs: {folder} has no checkpoints/update_*.pt")
        for update, path in checkpoints:
            payload = load_checkpoint(path)
            log_std = payload["model"]["log_std"].double().numpy().ravel()
            p_saturated = 2 * norm.sf(SATURATION_U / np.exp(log_std))
            for dim, (value, p) in enumerate(zip(log_std, p_saturated)):
                rows.append(
                    {
                        "arch": payload["arch"],
                        "n": int(payload["n_sections"]),
                        "seed": int(payload["config"]["seed"]),
                        "update": int(update),
                        "dim": dim,
                        "log_std": float(value),
                        "p_saturated": float(p),
                    }
                )
    return pl.DataFrame(rows)


def write_log_std(runs: list[Path], out_stem: Path, figure: Path) -> list[Path]:
    """STEM.csv (every dimension at every checkpoint), STEM.md (first and last checkpoint per
    training: mean, min and max over dimensions) and the figure."""
    rows = log_std_rows(runs)
    csv_path, md = out_stem.with_suffix(".csv"), out_stem.with_suffix(".md")
    buffer = io.StringIO()
    rows.write_csv(buffer)
    write_text(csv_path, buffer.getvalue())
    per = (
        rows.group_by(["arch", "n", "seed", "update"])
        .agg(
            pl.col("log_std").mean().alias("mean"),
            pl.col("log_std").min().alias("min"),
            pl.col("log_std").max().alias("max"),
            pl.col("p_saturated").mean().alias("p_sat"),
        )
        .sort(["arch", "n", "seed", "update"])
    )
    lines = [
        "**Log-std of the pre-tanh Gaussian per action dimension** (mean [min, max] over dimensions), "
        f"first and last checkpoint; p_sat: mean chance that noise alone saturates a force (|u| > {SATURATION_U:.2f}).",
        "",
        "| arch | n | seed | update | log-std mean [min, max] | p_sat |",
        "|---|---|---|---|---|---|",
    ]
    for _, run in per.group_by(["arch", "n", "seed"], maintain_order=True):
        for r in (run.row(0, named=True), run.row(run.height - 1, named=True)):
            lines.append(
                f"| {r['arch']} | {r['n']} | {r['seed']} | {r['update']} | "
                f"{r['mean']:.2f} [{r['min']:.2f}, {r['max']:.2f}] | {r['p_sat']:.3f} |"
            )
    write_text(md, "\n".join(lines) + "\n")
    return [csv_path, md, log_std_figure(rows, figure)]


def log_std_figure(rows: pl.DataFrame, out: Path) -> Path:
    """Log-std per action dimension against update, one panel per n: each dimension a thin line,
    the mean over dimensions a thick one, per arch."""
    ns = sorted(set(rows["n"].to_list()))
    fig, axes = plt.subplots(1, len(ns), figsize=(3.4 * len(ns), 3.4), squeeze=False, sharey=True)
    for j, n in enumerate(ns):
        ax = axes[0, j]
        for arch in ARCHS:
            policy = POLICIES[arch]
            cell = rows.filter((pl.col("n") == n) & (pl.col("arch") == arch))
            # In (seed, dim) order: overlapping translucent lines blend in the order they are drawn.
            for _, part in cell.sort("seed", "dim", "update").group_by(["seed", "dim"], maintain_order=True):
                ax.plot(part["update"], part["log_std"], color=policy.colour, alpha=0.25, linewidth=0.6)
            if not cell.is_empty():
                mean = cell.group_by("update").agg(pl.col("log_std").mean()).sort("update")
                ax.plot(mean["update"], mean["log_std"], color=policy.colour, linewidth=2, label=policy.legend)
        ax.set_title(f"n = {n}")
        ax.set_xlabel("update")
    axes[0, 0].set_ylabel("log-std of u (pre-tanh)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Exploration noise per action dimension (thin: each dimension and seed; thick: mean)", y=1.03)
    return save_figure(fig, out)
