"""Two lakes of one grid that differ in one factor (fp32 vs bf16 training, the default vs the
paper budget, ...), compared per (scenario, arch, n).

Each lake has a label (``fp32``, ``paper``): the *base* and the *other*. Per cell: the success
rate with its Wilson interval and the mean final distance with its two-level bootstrap interval
in each lake, and P(other improves on base) on both metrics with its bootstrap interval (the
statistics of the MAPPO-vs-PPO table). A metric has moved *beyond noise* when the whole interval
of P(other better) lies on one side of 1/2. Only seeds present in both lakes are compared, and a
cell with fewer than two is not judged: one training per lake cannot separate the factor from
that training's luck. Given both lakes' curves, :func:`compare_sooner` adds the sample
efficiency: per arch, P(a training of the other lake reaches a success level before one of the
base lake), on the same seeds.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCHS
from softarm.lake.summary import summarize
from softarm.metrics import FINAL_DISTANCE, SUCCESS_RATE
from softarm.report.data import read_table, seed_groups
from softarm.report.labels import POLICIES
from softarm.report.plotting import error_bars, save_figure
from softarm.report.render import write_csv
from softarm.report.sample_efficiency import checkpoint_scores, sooner, sooner_markdown, steps_to_level
from softarm.stats import bootstrap_ci, probability_of_improvement

MIN_SEEDS = 2
"""Seeds in both lakes below which a cell is not judged (its CI holds no training-to-training spread)."""
LABEL = re.compile(r"[a-z][a-z0-9_]*")
COMPARED = {"success": SUCCESS_RATE, "distance": FINAL_DISTANCE}
"""The metrics compared, by the prefix of their columns."""


def fields(base: str, other: str) -> tuple[str, ...]:
    """The CSV columns of a comparison of lake ``base`` with lake ``other``."""
    return (
        "scenario",
        "arch",
        "n",
        "seeds",
        f"episodes_{base}",
        f"episodes_{other}",
        *(f"{m}_{lake}{s}" for m in COMPARED for lake in (base, other) for s in ("", "_low", "_high")),
        *(f"p_{other}_better_{m}{s}" for m in COMPARED for s in ("", "_low", "_high")),
        "verdict",
    )


def verdict(directions: list[int], seeds: int) -> str | None:
    """Per metric +1 (better beyond noise), -1 (worse) or 0 -> better, worse, mixed, within noise;
    None when the cell has fewer than MIN_SEEDS seeds."""
    if seeds < MIN_SEEDS:
        return None
    up, down = 1 in directions, -1 in directions
    return {(True, False): "better", (False, True): "worse", (True, True): "mixed"}.get((up, down), "within noise")


def compare(episodes: dict[str, pl.DataFrame], base: str, other: str, n_boot: int = 1000) -> list[dict]:
    """One row per learned (scenario, arch, n) present in both ``episodes[base]`` and
    ``episodes[other]`` (final checkpoints), with the columns of ``fields``."""
    rows = []
    learned = {
        lake: set(
            episodes[lake].filter(pl.col("arch").is_in(ARCHS)).select("scenario", "arch", "n").unique().iter_rows()
        )
        for lake in (base, other)
    }
    cells = sorted(learned[base] & learned[other], key=lambda c: (c[0], ARCHS.index(c[1]), c[2]))
    for scenario, arch, n in cells:
        row: dict = {"scenario": scenario, "arch": arch, "n": int(n)}
        parts = {
            lake: episodes[lake].filter(
                (pl.col("scenario") == scenario) & (pl.col("arch") == arch) & (pl.col("n") == n)
            )
            for lake in (base, other)
        }
        # Only seeds of both lakes: a seed's luck must not pass for the factor.
        seeds = sorted(set(parts[base]["seed"].to_list()) & set(parts[other]["seed"].to_list()))
        if not seeds:
            continue
        parts = {lake: part.filter(pl.col("seed").is_in(seeds)) for lake, part in parts.items()}
        row["seeds"] = len(seeds)
        for lake, part in parts.items():
            cell = summarize(part, by=()).row(0, named=True)
            row |= {
                f"episodes_{lake}": cell["episodes"],
                f"success_{lake}": 100 * cell["success_rate"],
                f"success_{lake}_low": 100 * cell["success_low"],
                f"success_{lake}_high": 100 * cell["success_high"],
            }
            # The mean beside its interval: the bootstrap's estimate, over the seeds in order.
            mean, low, high = bootstrap_ci(seed_groups(part, FINAL_DISTANCE.column), n_boot=n_boot)
            row |= {f"distance_{lake}": mean, f"distance_{lake}_low": low, f"distance_{lake}_high": high}
        directions = []
        for metric, measure in COMPARED.items():
            p, low, high = probability_of_improvement(
                seed_groups(parts[other], measure.column),
                seed_groups(parts[base], measure.column),
                lower_is_better=not measure.higher_is_better,
                n_boot=n_boot,
            )
            row |= {
                f"p_{other}_better_{metric}": p,
                f"p_{other}_better_{metric}_low": low,
                f"p_{other}_better_{metric}_high": high,
            }
            directions.append(1 if low > 0.5 else -1 if high < 0.5 else 0)
        row["verdict"] = verdict(directions, len(seeds))
        rows.append(row)
    return rows


def compare_sooner(per_seed: dict[str, pl.DataFrame], base: str, other: str, n_boot: int = 1000) -> list[dict]:
    """Per arch of both lakes: P(a training of ``other`` reaches the level in fewer env steps than
    one of ``base`` at the same n), pooled over the n where the lakes share at least MIN_SEEDS
    seeds, on those seeds only. ``per_seed``: label -> ``sample_efficiency.steps_to_level``. The
    rows are :func:`~softarm.report.sample_efficiency.sooner`'s (X the other lake, Y the base), with
    ``arch`` and ``seeds_per_n``."""
    rows = []
    for arch in ARCHS:
        parts = {label: per_seed[label].filter(pl.col("arch") == arch) for label in (base, other)}
        kept, seeds_per_n = [], {}
        for n in sorted(set(parts[base]["n"]) & set(parts[other]["n"])):
            cells = {label: part.filter(pl.col("n") == n) for label, part in parts.items()}
            seeds = set(cells[base]["seed"]) & set(cells[other]["seed"])
            if len(seeds) >= MIN_SEEDS:
                seeds_per_n[int(n)] = len(seeds)
                kept += [
                    cell.filter(pl.col("seed").is_in(seeds)).with_columns(arch=pl.lit(label))
                    for label, cell in cells.items()
                ]
        if kept:
            rows.append({"arch": arch, **sooner(pl.concat(kept), other, base, n_boot), "seeds_per_n": seeds_per_n})
    return rows


def sooner_section(lakes: dict[str, tuple[Path, Path]], level: float, n_boot: int = 1000) -> str:
    """The sample-efficiency table of two lakes, ``lakes`` = {base: (lake, curves), other: (lake,
    curves)}: each curves lake's checkpoints at the env steps of its lake's training table."""
    base, other = lakes
    per_seed = {
        label: steps_to_level(checkpoint_scores(read_table(curves, "episodes"), read_table(lake, "training")), level)
        for label, (lake, curves) in lakes.items()
    }
    rows = compare_sooner(per_seed, base, other, n_boot=n_boot)
    if not rows:
        curves = [str(curves) for _, curves in lakes.values()]
        raise ValueError(
            f"the curves {curves[0]} and {curves[1]} share no arch with {MIN_SEEDS} seeds or more at one n"
        )
    return sooner_markdown(rows, level, lakes=(base, other), min_seeds=MIN_SEEDS)


def _with_interval(row: dict, key: str, fmt: str) -> str:
    return f"{row[key]:{fmt}} [{row[key + '_low']:{fmt}}, {row[key + '_high']:{fmt}}]"


def write_markdown(rows: list[dict], path: Path, base: str, other: str, note: str = "", extra: str = "") -> Path:
    lines = [
        f"**{base} vs {other}**, final checkpoints. Success: % [Wilson 95 % CI] over the pooled episodes; "
        "final distance [m]: mean [95 % CI, two-level bootstrap over seeds and episodes]; "
        f"P({other} better): rliable-style P(X > Y) over episodes [95 % bootstrap CI] "
        "(final distance: lower is better). "
        f"Verdict: {other} better or worse beyond noise when an interval of P({other} better) lies wholly above "
        f"or below 1/2 (mixed: one metric each way); cells with fewer than {MIN_SEEDS} seeds in both lakes "
        "are not judged.",
        "",
        f"| scenario | arch | n | seeds | success {base} | success {other} | distance {base} | distance {other} | "
        f"P({other} better) success | P({other} better) distance | verdict |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ci = functools.partial(_with_interval, r)
        lines.append(
            f"| {r['scenario']} | {r['arch']} | {r['n']} | {r['seeds']} | {ci(f'success_{base}', '.1f')} | "
            f"{ci(f'success_{other}', '.1f')} | {ci(f'distance_{base}', '.4f')} | {ci(f'distance_{other}', '.4f')} | "
            f"{ci(f'p_{other}_better_success', '.3f')} | {ci(f'p_{other}_better_distance', '.3f')} | "
            f"{r['verdict'] or 'not judged'} |"
        )
    if note:
        lines += ["", note]
    return write_text(path, "\n".join(lines) + "\n" + ("\n" + extra if extra else ""))


def figure(rows: list[dict], out: Path, base: str, other: str) -> Path:
    """Per scenario (a row of panels): success and final distance per n in both lakes, and
    P(other better) per n, per arch."""
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    fig, axes = plt.subplots(len(scenarios), 3, figsize=(14, 3.8 * len(scenarios)), squeeze=False)
    offsets = {base: -0.12, other: 0.12}
    archs = list(dict.fromkeys(r["arch"] for r in rows))
    shift = {arch: 0.08 * (i - (len(archs) - 1) / 2) for i, arch in enumerate(archs)}
    ns = sorted({r["n"] for r in rows})
    for scenario, (ax_success, ax_distance, ax_p) in zip(scenarios, axes, strict=True):
        for arch in archs:
            cell = [r for r in rows if r["arch"] == arch and r["scenario"] == scenario]
            x = np.array([ns.index(r["n"]) for r in cell], dtype=float)
            for lake in (base, other):
                for ax, key in ((ax_success, "success"), (ax_distance, "distance")):
                    est = [r[f"{key}_{lake}"] for r in cell]
                    err = error_bars(
                        est, [r[f"{key}_{lake}_low"] for r in cell], [r[f"{key}_{lake}_high"] for r in cell]
                    )
                    ax.errorbar(
                        x + offsets[lake] + shift[arch],
                        est,
                        yerr=err,
                        capsize=3,
                        marker="o" if lake == base else "s",
                        ls="none",
                        color=POLICIES[arch].colour,
                        mfc="white" if lake == other else POLICIES[arch].colour,
                        label=f"{POLICIES[arch].legend}, {lake}",
                    )
            for metric, marker in (("success", "o"), ("distance", "s")):
                key = f"p_{other}_better_{metric}"
                est = [r[key] for r in cell]
                err = error_bars(est, [r[f"{key}_low"] for r in cell], [r[f"{key}_high"] for r in cell])
                ax_p.errorbar(
                    x + (0.08 if metric == "distance" else -0.08) + shift[arch] / 2,
                    est,
                    yerr=err,
                    capsize=3,
                    marker=marker,
                    ls="none",
                    color=POLICIES[arch].colour,
                    label=f"{POLICIES[arch].legend}, {metric}",
                )
        for ax in (ax_success, ax_distance, ax_p):
            ax.set_xticks(range(len(ns)), [str(n) for n in ns])
            ax.set_xlabel("sections n")
        ax_success.set_ylabel(f"{scenario}: success (%)"), ax_distance.set_ylabel("final distance (m)")
        ax_p.axhline(0.5, color="k", lw=0.8, ls=":"), ax_p.set_ylim(-0.02, 1.02)
        ax_p.set_ylabel(f"P({other} better than {base})")
    axes[0, 0].legend(fontsize=7), axes[0, 2].legend(fontsize=7)
    fig.suptitle(f"{base} vs {other}: final checkpoints (95 % CIs)")
    return save_figure(fig, out)


def write_comparison(
    rows: list[dict], out_stem: Path, figure_path: Path, base: str, other: str, note: str = "", extra: str = ""
) -> list[Path]:
    """STEM.csv and STEM.md (``extra``, e.g. the sample-efficiency table of :func:`compare_sooner`'s rows,
    after the table) and the figure."""
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    csv_path = out_stem.with_suffix(".csv")
    write_csv(csv_path, rows, fields(base, other))
    return [
        write_markdown(rows, out_stem.with_suffix(".md"), base, other, note, extra),
        csv_path,
        figure(rows, figure_path, base, other),
    ]
