"""fp32 against bf16 training (``train.precision``): does the faster learner learn the same?

Two lakes of the same grid, one trained in each precision, evaluated alike. Per (arch, n):
the success rate with its Wilson interval and the mean final distance with its two-level
bootstrap interval in each precision, and P(bf16 improves on fp32) on both metrics with its
bootstrap interval (the statistics of the MAPPO-vs-PPO table). A cell counts as *worse beyond
noise* when the whole interval of P(bf16 better) lies below 1/2 on either metric; only seeds
trained in both precisions are compared, and a cell with fewer than two is not judged.
"""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import atomic_write, write_text
from softarm.config import ARCHS
from softarm.report.data import seed_groups
from softarm.report.figures import COLORS, LABELS, error_bars
from softarm.report.tables import write_csv
from softarm.stats import bootstrap_ci, probability_of_improvement, wilson_interval

PRECISIONS = ("fp32", "bf16")
MIN_SEEDS = 2
"""Seeds in both precisions below which a cell is not judged (its CI holds no training-to-training spread)."""
FIELDS = (
    "arch",
    "n",
    "seeds",
    "episodes_fp32",
    "episodes_bf16",
    *(f"{m}_{p}{s}" for m in ("success", "distance") for p in PRECISIONS for s in ("", "_low", "_high")),
    *(f"p_bf16_better_{m}{s}" for m in ("success", "distance") for s in ("", "_low", "_high")),
    "worse_beyond_noise",
)


def compare(episodes: dict[str, pl.DataFrame], n_boot: int = 1000) -> list[dict]:
    """One row per learned (arch, n) present in both precisions' ``episodes`` (final checkpoints, one scenario)."""
    rows = []
    learned = {
        p: set(episodes[p].filter(pl.col("arch").is_in(ARCHS)).select("arch", "n").unique().iter_rows())
        for p in PRECISIONS
    }
    cells = sorted(learned["fp32"] & learned["bf16"], key=lambda c: (ARCHS.index(c[0]), c[1]))
    for arch, n in cells:
        row: dict = {"arch": arch, "n": int(n)}
        parts = {p: episodes[p].filter((pl.col("arch") == arch) & (pl.col("n") == n)) for p in PRECISIONS}
        # Only seeds trained in both precisions: a seed's luck must not pass for precision.
        seeds = sorted(set(parts["fp32"]["seed"].to_list()) & set(parts["bf16"]["seed"].to_list()))
        if not seeds:
            continue
        parts = {p: part.filter(pl.col("seed").is_in(seeds)) for p, part in parts.items()}
        row["seeds"] = len(seeds)
        for p, part in parts.items():
            success = part["success"].cast(pl.Float64).to_numpy()
            low, high = wilson_interval(int(success.sum()), success.size)
            row |= {
                f"episodes_{p}": part.height,
                f"success_{p}": 100 * success.mean(),
                f"success_{p}_low": 100 * float(low),
                f"success_{p}_high": 100 * float(high),
            }
            mean, low, high = bootstrap_ci(seed_groups(part, "final_distance"), n_boot=n_boot)
            row |= {f"distance_{p}": mean, f"distance_{p}_low": low, f"distance_{p}_high": high}
        for metric, column, lower in (("success", "success", False), ("distance", "final_distance", True)):
            p, low, high = probability_of_improvement(
                seed_groups(parts["bf16"], column),
                seed_groups(parts["fp32"], column),
                lower_is_better=lower,
                n_boot=n_boot,
            )
            row |= {
                f"p_bf16_better_{metric}": p,
                f"p_bf16_better_{metric}_low": low,
                f"p_bf16_better_{metric}_high": high,
            }
        # One training per precision cannot separate precision from the training's luck.
        row["worse_beyond_noise"] = (
            any(row[f"p_bf16_better_{m}_high"] < 0.5 for m in ("success", "distance"))
            if len(seeds) >= MIN_SEEDS
            else None
        )
        rows.append(row)
    return rows


VERDICT = {True: "yes", False: "no", None: f"not judged (< {MIN_SEEDS} seeds)"}


def _with_interval(row: dict, key: str, fmt: str) -> str:
    return f"{row[key]:{fmt}} [{row[key + '_low']:{fmt}}, {row[key + '_high']:{fmt}}]"


def write_markdown(rows: list[dict], path: Path, scenario: str, note: str = "") -> Path:
    lines = [
        f"**fp32 vs bf16 training** (`train.precision`), final checkpoints, scenario {scenario}. "
        "Success: % [Wilson 95 % CI] "
        "over the pooled episodes; final distance [m]: mean [95 % CI, two-level bootstrap over seeds and episodes]; "
        "P(bf16 better): rliable-style P(X > Y) over episodes [95 % bootstrap CI] (final distance: lower is better). "
        "Speed is not compared here (`softarm bench train` measures it).",
        "",
        "| arch | n | seeds | success fp32 | success bf16 | distance fp32 | distance bf16 | "
        "P(bf16 better) success | P(bf16 better) distance | worse beyond noise |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ci = functools.partial(_with_interval, r)

        lines.append(
            f"| {r['arch']} | {r['n']} | {r['seeds']} | {ci('success_fp32', '.1f')} | {ci('success_bf16', '.1f')} | "
            f"{ci('distance_fp32', '.4f')} | {ci('distance_bf16', '.4f')} | {ci('p_bf16_better_success', '.3f')} | "
            f"{ci('p_bf16_better_distance', '.3f')} | {VERDICT[r['worse_beyond_noise']]} |"
        )
    if note:
        lines += ["", note]
    return write_text(path, "\n".join(lines) + "\n")


def figure(rows: list[dict], out: Path, scenario: str) -> Path:
    """Success (with Wilson CIs) per n in both precisions, and P(bf16 better) per n, per arch."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    offsets = {"fp32": -0.12, "bf16": 0.12}
    ns = sorted({r["n"] for r in rows})
    for arch in dict.fromkeys(r["arch"] for r in rows):
        cell = [r for r in rows if r["arch"] == arch]
        x = np.array([ns.index(r["n"]) for r in cell], dtype=float)
        for p in PRECISIONS:
            for ax, key in ((axes[0], "success"), (axes[1], "distance")):
                est = [r[f"{key}_{p}"] for r in cell]
                err = error_bars(est, [r[f"{key}_{p}_low"] for r in cell], [r[f"{key}_{p}_high"] for r in cell])
                ax.errorbar(
                    x + offsets[p] + (0.04 if arch == "mappo" else -0.04),
                    est,
                    yerr=err,
                    capsize=3,
                    marker="o" if p == "fp32" else "s",
                    ls="none",
                    color=COLORS.get(arch),
                    mfc="white" if p == "bf16" else COLORS.get(arch),
                    label=f"{LABELS.get(arch, arch)}, {p}",
                )
        for metric, marker in (("success", "o"), ("distance", "s")):
            est = [r[f"p_bf16_better_{metric}"] for r in cell]
            err = error_bars(
                est, [r[f"p_bf16_better_{metric}_low"] for r in cell], [r[f"p_bf16_better_{metric}_high"] for r in cell]
            )
            axes[2].errorbar(
                x + (0.08 if metric == "distance" else -0.08) + (0.03 if arch == "mappo" else -0.03),
                est,
                yerr=err,
                capsize=3,
                marker=marker,
                ls="none",
                color=COLORS.get(arch),
                label=f"{LABELS.get(arch, arch)}, {metric}",
            )
    for ax in axes:
        ax.set_xticks(range(len(ns)), [str(n) for n in ns])
        ax.set_xlabel("sections n")
    axes[0].set_ylabel("success (%)"), axes[1].set_ylabel("final distance (m)")
    axes[2].axhline(0.5, color="k", lw=0.8, ls=":"), axes[2].set_ylim(-0.02, 1.02)
    axes[2].set_ylabel("P(bf16 better than fp32)")
    axes[0].legend(fontsize=7), axes[2].legend(fontsize=7)
    fig.suptitle(f"fp32 vs bf16 training: final checkpoints, scenario {scenario} (95 % CIs)")
    out = atomic_write(out, lambda handle: fig.savefig(handle, format="png", dpi=120, bbox_inches="tight"))
    plt.close(fig)
    return out


def write_precision(rows: list[dict], out_stem: Path, figure_path: Path, scenario: str, note: str = "") -> list[Path]:
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    csv_path = out_stem.with_suffix(".csv")
    write_csv(csv_path, rows, FIELDS)
    return [
        write_markdown(rows, out_stem.with_suffix(".md"), scenario, note),
        csv_path,
        figure(rows, figure_path, scenario),
    ]
