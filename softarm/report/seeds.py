"""Each training seed's success per (scenario, arch, n): the spread a cell's mean hides, as a
table and a strip plot beside the scripted controller."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCHS
from softarm.lake.summary import summarize
from softarm.report.labels import POLICIES, SCENARIOS
from softarm.report.plotting import reference_line, save_figure
from softarm.report.render import markdown_table, write_csv
from softarm.stats import global_seed

SEED_FIELDS = (
    "scenario",
    "arch",
    "n",
    "seed",
    "episodes",
    "success_rate",
    "success_low",
    "success_high",
    "final_distance_mean",
    "final_distance_sd",
)


def per_seed(episodes: pl.DataFrame) -> list[dict]:
    """One row per (scenario, arch, n, seed) of the final-checkpoint episodes: each training's
    success (%, Wilson 95 %) and mean final distance [m], so a cell's spread over seeds shows."""
    cells = summarize(episodes.filter(pl.col("arch").is_in(ARCHS)), by=("scenario", "arch", "n", "seed"))
    rows = cells.select(SEED_FIELDS).with_columns(
        pl.col(c) * 100 for c in ("success_rate", "success_low", "success_high")
    )
    return rows.to_dicts()


def write_per_seed(rows: list[dict], out_stem: Path) -> list[Path]:
    """STEM.csv (every field) and STEM.md: per (scenario, arch, n), each seed's success and the range."""
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault((row["scenario"], row["arch"], row["n"]), []).append(row)
    body = []
    for (scenario, arch, n), cell in sorted(cells.items(), key=lambda kv: (kv[0][0], ARCHS.index(kv[0][1]), kv[0][2])):
        cell = sorted(cell, key=lambda r: r["seed"])
        rates = [r["success_rate"] for r in cell]
        shown = ", ".join(f"{r['seed']}: {r['success_rate']:.1f}" for r in cell)
        body.append([scenario, arch, str(n), str(len(cell)), shown, f"[{min(rates):.1f}, {max(rates):.1f}]"])
    lines = markdown_table(
        "**Success per training seed** (final checkpoint, % of episodes; [min, max] over seeds). "
        "A wide range marks a cell whose mean hides seeds that failed.",
        ["Scenario", "Arch", "n", "seeds", "success per seed (%)", "range (%)"],
        body,
    )
    md = write_text(out_stem.with_suffix(".md"), "\n".join(lines) + "\n")
    return [md, write_csv(out_stem.with_suffix(".csv"), rows, SEED_FIELDS)]


def per_seed_figure(rows: list[dict], out: Path, reference: dict[tuple[str, int], float] | None = None) -> Path:
    """Each training seed's success vs n, one strip per arch, one panel per scenario (seaborn); the
    panels share their y-axis. ``reference``: (scenario, n) -> the scripted controller's success (%),
    drawn as a dashed segment across each n's strips (:func:`softarm.report.plotting.scripted_reference`);
    None: none drawn."""
    import seaborn as sns

    legends = {arch: POLICIES[arch].legend for arch in ARCHS}
    frame = pl.DataFrame(rows).with_columns(pl.col("arch").replace_strict(legends).alias("policy")).to_pandas()
    scenarios = [s for s in SCENARIOS if s in set(frame["scenario"])]
    drawn = [a for a in ARCHS if a in set(frame["arch"])]
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.2 * len(scenarios), 3.6), squeeze=False, sharey=True)
    order = sorted(set(frame["n"]))
    reference = reference or {}
    for ax, scenario in zip(axes[0], scenarios):
        with global_seed(0):  # seaborn jitters a strip of several points with numpy's global generator
            sns.stripplot(
                data=frame[frame["scenario"] == scenario],
                x="n",
                y="success_rate",
                hue="policy",
                hue_order=[legends[a] for a in drawn],
                palette=[POLICIES[a].colour for a in drawn],
                order=order,
                dodge=True,
                jitter=0.15,
                size=6,
                alpha=0.8,
                ax=ax,
            )
        lines = [(k, reference[(scenario, n)]) for k, n in enumerate(order) if (scenario, n) in reference]
        for index, (k, value) in enumerate(lines):  # strips sit at 0, 1, ... in the order of n
            reference_line(ax, value, k - 0.45, k + 0.45, label=index == 0)
        ax.set_title(SCENARIOS[scenario].label)
        ax.set_xlabel("sections n")
        ax.set_ylabel("success per seed (%)")
        ax.set_ylim(-3, 103)
        if ax is not axes[0, 0]:
            ax.get_legend().remove()
    axes[0, 0].legend(fontsize=8, title=None)
    dashed = "; dashed: scripted controller" if reference else ""
    fig.suptitle(f"Success of each training seed (final checkpoint{dashed})")
    return save_figure(fig, out)
