"""The paper's Tables I and II for our runs, and the two figures drawn from their cells.

Each summary row is one (scenario, metric, policy, n) cell: the mean, the sd over episodes
(what the paper prints after ±), and a 95 % interval (two-level bootstrap over seeds and
episodes; Wilson for success rates, which are in percent as in the paper). Beside the paper's
metrics the tables give the force saturation (the share of applied force components at the
box's edge), rank the learners against the scripted controller, and, given the mean-action
evaluations, count the training seeds whose mean action succeeds. :func:`metric_vs_n` draws
every cell against n; :func:`paper_comparison` draws Table I beside the paper's.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.config import ARCHS, BASELINES, PAPER_ARCHS
from softarm.lake.summary import summarize, unique_episodes
from softarm.metrics import PAPER_METRICS, SATURATION, SUCCESS_RATE
from softarm.paper_data import paper_tables
from softarm.report.data import seed_groups
from softarm.report.labels import POLICIES, REFERENCE, SCENARIOS
from softarm.report.plotting import row_bars, save_figure
from softarm.report.render import write_csv, write_paper_latex, write_paper_markdown
from softarm.stats import bootstrap_ci, wilson_interval

TABLE_METRICS = (*PAPER_METRICS, SATURATION)
"""The tables' rows: the paper's, then the force saturation beside the action magnitude's scale."""
WITH_SD = ("final_distance", "episode_length", "saturation")
"""The metrics whose cells print ± sd over episodes (the paper's, and the saturation)."""
SUMMARY_FIELDS = (
    "scenario",
    "metric",
    "arch",
    "policy",
    "n",
    "mean",
    "sd",
    "ci_low",
    "ci_high",
    "ci_method",
    "episodes",
    "seeds",
)


def summarise(episodes: pl.DataFrame, n_boot: int = 1000) -> list[dict]:
    """One row per (scenario, metric, arch, n) of the final-checkpoint episodes.

    Mean, sd (ddof 1) and the Wilson interval come from :func:`softarm.lake.summary.summarize`, the
    one per-cell summary (``softarm lake summary`` prints the same numbers); the other metrics'
    intervals are two-level bootstraps over that summary's deduplicated episodes.
    """
    episodes = unique_episodes(episodes)
    cells = summarize(episodes, by=("scenario", "arch", "n")).iter_rows(named=True)
    groups = episodes.partition_by(["scenario", "arch", "n"], as_dict=True)
    rows = []
    for summary in cells:
        scenario, arch, n = summary["scenario"], summary["arch"], summary["n"]
        cell = groups[(scenario, arch, n)]
        for metric in TABLE_METRICS:
            episodes_used, seeds_used = summary["episodes"], summary["seeds"]
            if metric is SUCCESS_RATE:
                mean, sd, method = 100 * summary["success_rate"], None, "wilson"
                low, high = 100 * summary["success_low"], 100 * summary["success_high"]
            elif metric is SATURATION:  # recorded since a later version: old episodes have none
                known = cell.filter(pl.col(metric.column).is_not_null())
                if known.is_empty():
                    continue
                percent = [100 * g for g in seed_groups(known, metric.column)]
                mean, low, high = bootstrap_ci(percent, n_boot=n_boot)
                sd, method = float(np.concatenate(percent).std(ddof=1)) if known.height > 1 else None, "bootstrap"
                episodes_used, seeds_used = known.height, len(percent)
            else:
                _, low, high = bootstrap_ci(seed_groups(cell, metric.column), n_boot=n_boot)
                mean, sd, method = summary[f"{metric.name}_mean"], summary[f"{metric.name}_sd"], "bootstrap"
            rows.append(
                {
                    "scenario": scenario,
                    "metric": metric.name,
                    "arch": arch,
                    "policy": POLICIES[arch].paper,
                    "n": int(n),
                    "mean": float(mean),
                    "sd": sd,
                    "ci_low": float(low),
                    "ci_high": float(high),
                    "ci_method": method,
                    "episodes": episodes_used,
                    "seeds": seeds_used,
                }
            )
    return rows


def _cell_text(row: dict | None, decimals: int, with_ci: bool = True) -> str:
    if row is None:
        return "–"
    text = f"{row['mean']:.{decimals}f}"
    if row["sd"] is not None and row["metric"] in WITH_SD:
        text += f" ± {row['sd']:.{decimals}f}"
    if with_ci and row["arch"] != REFERENCE:  # the reference's episodes are one episode repeated
        text += f" [{row['ci_low']:.{decimals}f}, {row['ci_high']:.{decimals}f}]"
    return text


def table_layout(rows: list[dict], columns: list[tuple[str, int]]) -> list[list[str]]:
    """The paper's body: per metric a Centralised and a Distributed line, then the scripted
    reference's; one column per (scenario, n). A metric no cell has (saturation in a lake that
    predates it) has no lines."""
    index = {(r["scenario"], r["metric"], r["arch"], r["n"]): r for r in rows}
    archs = [arch for arch in (*ARCHS, REFERENCE) if any(r["arch"] == arch for r in rows)]
    body = []
    for metric in TABLE_METRICS:
        if not any(r["metric"] == metric.name for r in rows):
            continue
        for arch in archs:
            body.append(
                [metric.label, POLICIES[arch].row]
                + [_cell_text(index.get((s, metric.name, arch, n)), metric.decimals) for s, n in columns]
            )
    return body


def table_caption(rows: list[dict]) -> str:
    """What the cells hold, and what their intervals measure, for the learner rows ``rows``."""
    learners = [r for r in rows if r["arch"] in ARCHS and r["metric"] == SUCCESS_RATE.name]
    seeds = sorted({r["seeds"] for r in learners})
    if seeds == [1]:
        spread = (
            "One training per cell: the intervals hold the spread of that training's episodes only, "
            "not the spread between trainings, which is far larger (docs/results/precision.md)."
        )
    else:
        spread = f"Trainings per cell: {', '.join(map(str, seeds))}; episodes pooled over them."
    return (
        "Mean over episodes, ± sd over episodes for final distance, episode length and force saturation, "
        "[95 % CI] (two-level bootstrap over training seeds and their episodes; Wilson for success rates). "
        "Force saturation: the share of applied force components at |f| >= 0.99 f_max. The scripted "
        "controller is the reference (no training, no noise: its episodes repeat one episode, so it has "
        f"no interval). {spread}"
    )


def scenario_table(which: str, ns: list[int]) -> tuple[list[tuple[str, int]], str]:
    """Columns and caption of Table I (``scenario1``) or Table II (``scenario2_3``)."""
    if which == "scenario1":
        return [("nominal", n) for n in ns], "Scenario 1 (nominal reaching), final checkpoints."
    if which == "scenario2_3":
        return (
            [("disturbance", n) for n in ns] + [("actuator_failure", n) for n in ns],
            "Scenario 2 (recovery from disturbance) and Scenario 3 (actuator failure, every n).",
        )
    raise ValueError(f"unknown table {which!r}; expected scenario1 or scenario2_3")


MEAN_ACTION_LABEL = "Success, mean action (seeds)"


def mean_action_rows(episodes: pl.DataFrame) -> list[dict]:
    """Per (scenario, arch, n): the training seeds whose mean-action episodes all succeed (one
    episode on the paper's fixed task), k of S, as table rows (metric ``mean_action_success``: the
    fraction, with a Wilson interval over seeds)."""
    rows = []
    cells = unique_episodes(episodes.filter(pl.col("arch").is_in(ARCHS) & pl.col("deterministic")))
    for (scenario, arch, n), part in sorted(cells.group_by(["scenario", "arch", "n"]), key=lambda kv: kv[0]):
        per_seed = part.group_by("seed").agg(pl.col("success").all())
        k, total = int(per_seed["success"].sum()), per_seed.height
        low, high = wilson_interval(np.array([k]), np.array([total]))
        rows.append(
            {
                "scenario": scenario,
                "metric": "mean_action_success",
                "arch": arch,
                "policy": POLICIES[arch].paper,
                "n": int(n),
                "mean": k / total,
                "sd": None,
                "ci_low": float(low[0]),
                "ci_high": float(high[0]),
                "ci_method": "wilson over seeds",
                "episodes": part.height,
                "seeds": total,
                "succeeded": k,
            }
        )
    return rows


def mean_action_layout(rows: list[dict], columns: list[tuple[str, int]]) -> list[list[str]]:
    """A row per arch: in each (scenario, n) column, k/S of the seeds whose mean action succeeds."""
    index = {(r["scenario"], r["arch"], r["n"]): r for r in rows}
    archs = [arch for arch in ARCHS if any(r["arch"] == arch for r in rows)]
    return [
        [MEAN_ACTION_LABEL, POLICIES[arch].row]
        + [
            f"{index[(s, arch, n)]['succeeded']}/{index[(s, arch, n)]['seeds']}" if (s, arch, n) in index else "–"
            for s, n in columns
        ]
        for arch in archs
    ]


def write_scenario_table(
    rows: list[dict], which: str, out_stem: Path, mean_action: list[dict] | None = None
) -> list[Path]:
    """Writes ``<out_stem>.md``, ``.tex`` and ``.csv``; returns their paths. ``mean_action``
    (:func:`mean_action_rows`) adds a row per arch under the paper's rows."""
    ns = sorted({r["n"] for r in rows if r["arch"] in ARCHS})
    columns, caption = scenario_table(which, ns)
    scenarios = {s for s, _ in columns}
    body = table_layout(rows, columns)
    if mean_action:
        mean_action = [r for r in mean_action if r["scenario"] in scenarios]
        body += mean_action_layout(mean_action, columns)
        rows = rows + mean_action
    shown = [r for r in rows if r["scenario"] in scenarios]
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    return [
        write_paper_markdown(out_stem.with_suffix(".md"), caption, columns, body, table_caption(shown)),
        write_paper_latex(out_stem.with_suffix(".tex"), caption, columns, body),
        write_csv(out_stem.with_suffix(".csv"), shown, SUMMARY_FIELDS),
    ]


def metric_vs_n(rows: list[dict], out: Path) -> Path:
    """Each metric vs n per scenario, with 95 % CIs, learners and baselines; a metric's row shares its y-axis."""
    scenarios = [s for s in SCENARIOS if any(r["scenario"] == s for r in rows)]
    fig, axes = plt.subplots(
        len(PAPER_METRICS), len(scenarios), figsize=(4 * len(scenarios), 11), squeeze=False, sharey="row"
    )
    for j, scenario in enumerate(scenarios):
        for i, metric in enumerate(PAPER_METRICS):
            ax = axes[i, j]
            for arch in (*ARCHS, *reversed(BASELINES)):
                cell = sorted(
                    (r for r in rows if r["scenario"] == scenario and r["metric"] == metric.name and r["arch"] == arch),
                    key=lambda r: r["n"],
                )
                if not cell:
                    continue
                ax.errorbar(
                    np.array([r["n"] for r in cell]),
                    np.array([r["mean"] for r in cell]),
                    yerr=row_bars(cell),
                    marker="o",
                    capsize=3,
                    color=POLICIES[arch].colour,
                    label=POLICIES[arch].legend,
                    linestyle="-" if arch in ARCHS else "--",
                )
            ax.set_xticks(sorted({r["n"] for r in rows}))
            if i == 0:
                ax.set_title(SCENARIOS[scenario].label)
            if j == 0:
                ax.set_ylabel(metric.label)
            if i == len(PAPER_METRICS) - 1:
                ax.set_xlabel("sections n")
    axes[0, 0].legend(fontsize=8)
    return save_figure(fig, out)


def paper_comparison(rows: list[dict], out: Path) -> Path:
    """Our Table I (95 % CI) beside the paper's published numbers (± sd where printed)."""
    paper = [r for r in paper_tables() if r["scenario"] == "nominal"]
    fig, axes = plt.subplots(1, len(PAPER_METRICS), figsize=(4.2 * len(PAPER_METRICS), 3.6), squeeze=False)
    for i, metric in enumerate(PAPER_METRICS):
        ax = axes[0, i]
        for arch in PAPER_ARCHS:
            policy = POLICIES[arch]
            ours = sorted(
                (r for r in rows if r["scenario"] == "nominal" and r["metric"] == metric.name and r["arch"] == arch),
                key=lambda r: r["n"],
            )
            if ours:
                ax.errorbar(
                    np.array([r["n"] for r in ours]) - 0.12,
                    np.array([r["mean"] for r in ours]),
                    yerr=row_bars(ours),
                    marker="o",
                    capsize=3,
                    color=policy.colour,
                    label=f"{policy.legend} (ours)",
                )
            published = sorted(
                (r for r in paper if r["metric"] == metric.name and r["policy"] == policy.paper), key=lambda r: r["n"]
            )
            ax.errorbar(
                np.array([r["n"] for r in published]) + 0.12,
                np.array([r["mean"] for r in published]),
                yerr=np.array([r["sd"] or 0.0 for r in published]),
                marker="s",
                mfc="none",
                capsize=3,
                linestyle=":",
                color=policy.colour,
                label=f"{policy.legend} (paper)",
            )
        ax.set_title(metric.label)
        ax.set_xlabel("sections n")
        ax.set_xticks([2, 3, 4, 6, 8, 12])
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Scenario 1: ours (95 % CI) vs the paper's Table I (± sd)")
    return save_figure(fig, out)
