"""Training: the curves (return, entropy and checkpoint success against update) and the cost of
each training (wall time, throughput, the Snakemake benchmark of its job)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCHS
from softarm.report.labels import POLICIES, colour, legend
from softarm.report.plotting import (
    reference_line,
    save_figure,
    scripted_success,
    seed_band,
    seed_band_note,
    seeds_per_cell,
)
from softarm.report.render import markdown_table, write_csv
from softarm.stats import wilson_interval

SMOOTHING_FRACTION = 0.01
"""The training panels' rolling mean spans this fraction of the longest training's updates
(100 of the paper's 10,000; none at the default 300): per-update returns are rollout noise."""


def smoothing_window(updates: int) -> int:
    """Updates in the training panels' rolling mean for trainings of ``updates`` updates (>= 1)."""
    return max(1, round(SMOOTHING_FRACTION * updates))


def training_curves(
    training: pl.DataFrame, curve_episodes: pl.DataFrame, out: Path, scripted: pl.DataFrame | None = None
) -> Path:
    """Fig. 4: mean return, entropy (training metrics) and checkpoint success vs update, per n.
    Each seed's return and entropy are first smoothed by a trailing rolling mean of
    :func:`smoothing_window` updates (the title says how many). The panels of a row share their
    y-axis. Return and entropy get a 95 % band over seeds only in cells of two or more seeds (the
    title says which); checkpoint success a Wilson band over the episodes pooled across seeds.
    ``scripted``: episodes of the lake (any archs; its scripted nominal ones are used), drawn as a
    dashed reference on the success row per n; None or none there: no reference."""
    ns = sorted(set(training["n"].to_list()) | set(curve_episodes["n"].to_list()))
    window = smoothing_window(int(training["update"].max() or 0))  # an empty table has no max: 1
    seeds = seeds_per_cell(training)
    reference = scripted_success(scripted)
    fig, axes = plt.subplots(3, len(ns), figsize=(3.2 * len(ns), 8), squeeze=False, sharex="col", sharey="row")
    for j, n in enumerate(ns):
        for arch in ARCHS:
            color = POLICIES[arch].colour
            train = training.filter((pl.col("n") == n) & (pl.col("arch") == arch)).sort("seed", "update")
            for i, column in enumerate(("mean_return", "entropy")):
                if train.is_empty():
                    continue
                # NaN (an update in which no episode ended) is skipped, not spread over the window.
                values = pl.col(column).fill_nan(None)
                smooth = train.with_columns(values.rolling_mean(window, min_samples=1).over("seed"))
                x, m, lo, hi = seed_band(smooth, column)
                axes[i, j].plot(x, m, color=color, label=POLICIES[arch].legend)
                if seeds[(arch, n)] >= 2:  # one seed has no spread between trainings to draw
                    axes[i, j].fill_between(x, lo, hi, color=color, alpha=0.2)
            curve = curve_episodes.filter((pl.col("n") == n) & (pl.col("arch") == arch))
            if curve.is_empty():
                continue
            per_update = (
                curve.group_by("update").agg(pl.col("success").sum().alias("k"), pl.len().alias("t")).sort("update")
            )
            rate = per_update["k"].to_numpy() / per_update["t"].to_numpy()
            band = np.column_stack(wilson_interval(per_update["k"].to_numpy(), per_update["t"].to_numpy()))
            x = per_update["update"].to_numpy()
            axes[2, j].plot(x, 100 * rate, "o-", color=color, label=POLICIES[arch].legend, ms=3)
            axes[2, j].fill_between(x, 100 * band[:, 0], 100 * band[:, 1], color=color, alpha=0.2)
        if n in reference:
            reference_line(axes[2, j], reference[n])
        axes[0, j].set_title(f"n = {n}")
        axes[2, j].set_xlabel("update")
    axes[2, 0].set_ylim(-3, 103)  # shared by the row: a rate in %
    for i, label in enumerate(("mean return", "policy entropy", "checkpoint success (%)")):
        axes[i, 0].set_ylabel(label)
    axes[0, 0].legend(fontsize=8)
    if reference:
        axes[2, 0].legend(fontsize=8)
    smoothed = f"\nreturn, entropy: trailing mean of {window} updates" if window > 1 else ""
    dashed = "; dashed: scripted controller" if reference else ""
    note = seed_band_note(seeds.values())
    fig.suptitle(f"Training curves ({note}; success: Wilson 95 % over the pooled episodes{dashed}){smoothed}")
    return save_figure(fig, out)


COST_FIELDS = (
    "arch",
    "n",
    "seeds",
    "updates",
    "env_steps",
    "wall_time_s",
    "wall_time_s_sd",
    "env_steps_per_s",
    "samples_per_s",
    "job_wall_s",
    "job_max_rss_mb",
    "job_cpu_time_s",
)


BENCHMARK_COLUMNS = ("s", "max_rss", "cpu_time")
"""The measurements of a Snakemake benchmark the cost table reads (``h:m:s`` is ``s`` as text)."""


def read_benchmark(path: Path) -> dict[str, float]:
    """The last line of a Snakemake benchmark TSV: :data:`BENCHMARK_COLUMNS` (s, max_rss in MB,
    cpu_time [s]) as numbers, NaN where Snakemake wrote ``NA`` (not measured). Anything else there
    is refused naming the file: read as NaN, it would pass for a measurement Snakemake did not make."""
    lines = [ln for ln in Path(path).read_text().splitlines() if ln.strip()]
    if len(lines) < 2:
        raise ValueError(f"benchmark file {path} holds no measurement")
    header, values = lines[0].split("\t"), lines[-1].split("\t")
    if len(values) != len(header):
        raise ValueError(f"benchmark file {path}: its last line has {len(values)} values for {len(header)} columns")
    out = {}
    for key, value in zip(header, values):
        if key not in BENCHMARK_COLUMNS:
            continue
        try:
            number = math.nan if value.strip() == "NA" else float(value)
        except ValueError:
            number = None
        if number is None or math.isinf(number):
            raise ValueError(f"benchmark file {path}: {key} is {value[:40]!r}, not a number (or NA)")
        out[key] = number
    return out


SUMMARY_FIELDS = ("arch", "n", "updates", "env_steps", "wall_time_s", "env_steps_per_s", "samples_per_s")
"""What the cost table reads of a ``train_summary.json``."""


def read_train_summary(path: Path) -> dict:
    """``path``'s :data:`SUMMARY_FIELDS`; a ValueError names the file where one is missing or not a
    number (``arch``: a name), or where the file is not a JSON mapping."""
    try:
        summary = json.loads(Path(path).read_text())
    except ValueError as err:
        raise ValueError(f"train summary {path} is not JSON ({err})") from None
    if not isinstance(summary, dict):
        raise ValueError(f"train summary {path} holds a JSON {type(summary).__name__}, not a mapping")
    for key in SUMMARY_FIELDS:
        if key not in summary:
            raise ValueError(f"train summary {path} has no {key!r}")
        value = summary[key]
        kind = str if key == "arch" else int if key in ("n", "updates", "env_steps") else (int, float)
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ValueError(
                f"train summary {path}: {key} is {str(value)[:40]!r}, not {'a name' if kind is str else 'a number'}"
            )
    return summary


def training_cost(summaries: list[Path], benchmarks: list[Path]) -> list[dict]:
    """Per (arch, n): means over seeds of the training's own timings and of its Snakemake benchmark.

    ``benchmarks[i]`` is the benchmark of the job that wrote ``summaries[i]``.
    """
    if len(summaries) != len(benchmarks):
        raise ValueError(f"{len(summaries)} train summaries but {len(benchmarks)} benchmark files")
    cells: dict[tuple[str, int], list[tuple[dict, dict]]] = {}
    for summary_path, bench_path in zip(summaries, benchmarks):
        summary = read_train_summary(summary_path)
        cells.setdefault((summary["arch"], summary["n"]), []).append((summary, read_benchmark(bench_path)))
    rows = []
    for (arch, n), runs in sorted(cells.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        wall = np.array([s["wall_time_s"] for s, _ in runs], dtype=float)
        rows.append(
            {
                "arch": arch,
                "n": n,
                "seeds": len(runs),
                "updates": int(np.mean([s["updates"] for s, _ in runs])),
                "env_steps": int(np.mean([s["env_steps"] for s, _ in runs])),
                "wall_time_s": float(wall.mean()),
                "wall_time_s_sd": float(wall.std()),
                "env_steps_per_s": float(np.mean([s["env_steps_per_s"] for s, _ in runs])),
                "samples_per_s": float(np.mean([s["samples_per_s"] for s, _ in runs])),
                "job_wall_s": float(np.mean([b.get("s", math.nan) for _, b in runs])),
                "job_max_rss_mb": float(np.mean([b.get("max_rss", math.nan) for _, b in runs])),
                "job_cpu_time_s": float(np.mean([b.get("cpu_time", math.nan) for _, b in runs])),
            }
        )
    return rows


def write_training_cost(rows: list[dict], out_stem: Path) -> list[Path]:
    """STEM.csv (every field) and STEM.md (the main ones)."""
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    csv_path = write_csv(out_stem.with_suffix(".csv"), rows, COST_FIELDS)
    lines = markdown_table(
        "**Training cost** per (arch, n), mean over seeds: the training's own timings "
        "(train_summary.json; Train wall sums every part of a resumed training) and the Snakemake "
        "benchmark of the job (start-up included; of a resumed training, its last job only).",
        [
            "Arch",
            "n",
            "Seeds",
            "Updates",
            "Env steps",
            "Train wall [s]",
            "Env steps/s",
            "Samples/s",
            "Job wall [s]",
            "Max RSS [MB]",
        ],
        [
            [
                r["arch"],
                str(r["n"]),
                str(r["seeds"]),
                str(r["updates"]),
                str(r["env_steps"]),
                f"{r['wall_time_s']:.1f} ± {r['wall_time_s_sd']:.1f}",
                f"{r['env_steps_per_s']:.0f}",
                f"{r['samples_per_s']:.0f}",
                f"{r['job_wall_s']:.1f}",
                f"{r['job_max_rss_mb']:.0f}",
            ]
            for r in rows
        ],
    )
    return [write_text(out_stem.with_suffix(".md"), "\n".join(lines) + "\n"), csv_path]


def training_cost_figure(rows: list[dict], out: Path) -> Path:
    """Wall time, env steps/s and learner samples/s per (arch, n): bars of the archs in ``rows`` only.
    The three panels are different quantities, each on its own y-axis."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), layout="constrained")  # room for each y-label
    ns = sorted({r["n"] for r in rows})
    present = {r["arch"] for r in rows}
    archs = [a for a in ARCHS if a in present] + sorted(present - set(ARCHS))
    width = 0.8 / max(1, len(archs))
    for k, arch in enumerate(archs):
        cell = {r["n"]: r for r in rows if r["arch"] == arch}
        pos = np.arange(len(ns)) + (k - (len(archs) - 1) / 2) * width
        for ax, key, label in zip(
            axes,
            ("wall_time_s", "env_steps_per_s", "samples_per_s"),
            ("training wall time [s]", "env steps / s", "learner samples / s"),
        ):
            ax.bar(
                pos,
                [cell[n][key] if n in cell else np.nan for n in ns],
                width,
                color=colour(arch),
                label=legend(arch),
            )
            ax.set_ylabel(label)
    for ax in axes:
        ax.set_xticks(np.arange(len(ns)), [str(n) for n in ns])
        ax.set_xlabel("sections n")
    axes[0].legend(fontsize=8)
    return save_figure(fig, out)
