"""The task family (``env.task.target_mode: sampled``): how the learners do over the workspace.

Each episode has its own target, the tip of a circular arc of the rod's length bent by theta in
the plane phi (:mod:`softarm.envs.task`); the lake records it (``target_x/y/z``, ``target_theta``,
``target_phi``). Three views of one lake, all with the training run as the unit of replication:

- :func:`workspace_summary` (here): per (scenario, arch, n), each of
  :data:`~softarm.metrics.WORKSPACE_SCORES` as the mean over training runs of each run's score
  (:func:`softarm.lake.summary.scores`), with a 95 % percentile-bootstrap interval over the runs
  (none for one training); the baselines, which have no training, give the mean over their
  episodes;
- :func:`~softarm.report.workspace_maps.success_map`: per (arch, n) and (theta, phi) bin, the mean
  over trainings of each training's success rate in the bin, drawn one heatmap per learner and n;
- :func:`~softarm.report.workspace_maps.success_by_distance`: per (arch, n) and bin of the target's
  distance from the rest tip, the same mean over trainings with its bootstrap band over them.

The two binned views, their figures and the target checks and binning they share with this
module are in :mod:`softarm.report.workspace_maps`; :func:`write_workspace` writes all three.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCHS, BASELINES
from softarm.lake.summary import scores
from softarm.metrics import WORKSPACE_SCORES, Metric
from softarm.report.labels import POLICIES, SCENARIOS
from softarm.report.render import interval, markdown_table, write_csv
from softarm.report.workspace_maps import (
    DISTANCE_BINS,
    DISTANCE_FIELDS,
    MAP_FIELDS,
    PHI_BINS,
    RUN_KEYS,
    THETA_BINS,
    check_targets,
    distance_edges,
    distance_figure,
    family_edges,
    success_by_distance,
    success_map,
    success_map_figure,
)
from softarm.stats import run_mean_ci


def _ordered(archs: set[str]) -> list[str]:
    """The learners, then the baselines, in ``archs``."""
    return [a for a in (*ARCHS, *BASELINES) if a in archs]


def run_scores(episodes: pl.DataFrame, by: Sequence[str] = RUN_KEYS) -> pl.DataFrame:
    """Per run: :func:`softarm.lake.summary.scores` of :data:`~softarm.metrics.WORKSPACE_SCORES`."""
    return scores(episodes, by=by, metrics=WORKSPACE_SCORES)


SUMMARY_FIELDS = ("scenario", "arch", "n", "metric", "value", "low", "high", "runs", "trainings", "episodes")
"""The summary CSV: one row per (scenario, arch, n, metric), values in the lake's unit (a rate,
metres, steps); ``runs`` the runs with a score (a settle step needs a settled episode), ``trainings``
the cell's trainings (0 for a baseline), ``episodes`` its episodes."""


def workspace_summary(episodes: pl.DataFrame, n_boot: int = 1000, seed: int = 0) -> list[dict]:
    """Per (scenario, arch, n, metric of WORKSPACE_SCORES): a learner's mean over its training runs
    of each run's score with a 95 % percentile-bootstrap interval over the runs (None for one
    run); a baseline's (no training) mean over its episodes, without an interval."""
    runs = run_scores(episodes)
    # A baseline has no training: its value is the mean over its episodes.
    pooled = run_scores(episodes.filter(~pl.col("arch").is_in(ARCHS)), by=("scenario", "arch", "n"))
    baseline = {(r["scenario"], r["arch"], r["n"]): r for r in pooled.iter_rows(named=True)}
    rows = []
    for (scenario, arch, n), cell in sorted(runs.group_by(["scenario", "arch", "n"]), key=lambda kv: kv[0]):
        learner = arch in ARCHS
        for metric in WORKSPACE_SCORES:
            if metric.name not in cell.columns:
                continue
            if learner:
                values = cell[metric.name].drop_nulls().to_numpy()
                value, low, high = run_mean_ci(values, n_boot, seed=seed) if values.size else (None, None, None)
                count = int(values.size)
            else:
                value, low, high, count = baseline[(scenario, arch, n)][metric.name], None, None, 0
            rows.append(
                {
                    "scenario": scenario,
                    "arch": arch,
                    "n": int(n),
                    "metric": metric.name,
                    "value": value,
                    "low": low,
                    "high": high,
                    "runs": count,
                    "trainings": cell.height if learner else 0,
                    "episodes": int(cell["episodes"].sum()),
                }
            )
    return rows


def _shown(metric: Metric, row: dict) -> str:
    """A summary value in the metric's unit, with its interval; the runs behind a settle step where
    fewer than the cell's trainings have one."""
    if row["value"] is None:
        return "–"

    def f(v: float) -> str:
        return f"{metric.scale * v:.{metric.unit_decimals}f}"

    text = f(row["value"]) + interval(row["low"], row["high"], f)
    if row["trainings"] and row["runs"] < row["trainings"]:
        text += f" ({row['runs']} runs)"
    return text


def summary_markdown(rows: list[dict], n_boot: int) -> str:
    """The table: one row per (scenario, arch, n), a column per score; its caption defines each."""
    cells: dict[tuple, dict[str, dict]] = {}
    for row in rows:
        cells.setdefault((row["scenario"], row["arch"], row["n"]), {})[row["metric"]] = row
    scenario_order = {s: i for i, s in enumerate(SCENARIOS)}
    archs = _ordered({key[1] for key in cells})
    metrics = [m for m in WORKSPACE_SCORES if any(m.name in c for c in cells.values())]
    trainings = sorted({r["trainings"] for r in rows if r["arch"] in ARCHS})
    body = []
    for key in sorted(cells, key=lambda k: (scenario_order.get(k[0], len(SCENARIOS)), k[0], archs.index(k[1]), k[2])):
        scenario, arch, n = key
        cell = cells[key]
        first = next(iter(cell.values()))
        if arch in ARCHS:
            count = "one training" if first["trainings"] == 1 else f"{first['trainings']} trainings"
        else:
            count = "baseline (episodes)"
        body.append(
            [scenario, POLICIES[arch].row if arch in POLICIES else arch, str(n), count]
            + [_shown(m, cell[m.name]) if m.name in cell else "–" for m in metrics]
        )
    if not trainings:
        spread = "The lake holds no learner cells."
    elif trainings[-1] == 1:
        spread = "**One training per cell: no interval is printed**; each learner's value describes that training only."
    else:
        counts = f"{trainings[0]}" if len(trainings) == 1 else f"{trainings[0]}-{trainings[-1]}"
        spread = (
            f"[95 % percentile-bootstrap interval of that mean over the cell's {counts} training runs "
            f"({n_boot} draws of the runs with replacement)]; none where a cell has one training."
        )
    caption = (
        "**Workspace summary** (task family: every episode its own target; final checkpoint). A "
        "training run's score is the mean over its evaluation episodes in the scenario: success "
        "(% of episodes that held the ball), settle step (the control step at which the tip entered "
        "the ball for the stay that succeeded, over the run's successful episodes; a run with none "
        "has no settle step, and `(k runs)` says how many have one), mean distance (tip to target, "
        "averaged over the episode's steps), within radius (% of steps ending within it) and final "
        "distance. A learner's value is the mean over its training runs of these scores (the "
        f"training is the unit of replication). {spread} Random and scripted have no training: "
        "their value is the mean over their episodes, with no interval."
    )
    header = ["scenario", "policy", "n", "trainings"] + [m.heading for m in metrics]
    return "\n".join(markdown_table(caption, header, body)) + "\n"


def write_workspace(
    episodes: pl.DataFrame,
    out_stem: Path,
    figure: Path,
    distance_figure_path: Path,
    theta_range: Sequence[float],
    phi_range: Sequence[float],
    length: float,
    scenario: str = "nominal",
    n_boot: int = 1000,
    bootstrap_seed: int = 0,
    bins: tuple[int, int, int] = (THETA_BINS, PHI_BINS, DISTANCE_BINS),
) -> list[Path]:
    """STEM.md and STEM.csv (the summary), STEM_map.csv and STEM_distance.csv (the figures' values),
    and the two figures of ``scenario``; every file written atomically."""
    check_targets(episodes)
    if scenario not in set(episodes["scenario"].to_list()):
        raise ValueError(f"the episodes hold no scenario {scenario!r}")
    rows = workspace_summary(episodes, n_boot, bootstrap_seed)
    theta_edges, phi_edges = family_edges(theta_range, phi_range, bins[0], bins[1])
    shown = episodes.filter(pl.col("scenario") == scenario)
    cells = success_map(shown, theta_edges, phi_edges, phi_range)
    edges = distance_edges(theta_range, length, bins[2])
    by_distance = success_by_distance(shown, edges, length, n_boot, bootstrap_seed)
    return [
        write_text(out_stem.with_suffix(".md"), summary_markdown(rows, n_boot)),
        write_csv(out_stem.with_suffix(".csv"), rows, SUMMARY_FIELDS),
        write_csv(out_stem.with_name(out_stem.name + "_map.csv"), cells, MAP_FIELDS),
        write_csv(out_stem.with_name(out_stem.name + "_distance.csv"), by_distance, DISTANCE_FIELDS),
        success_map_figure(cells, theta_edges, phi_edges, scenario, figure),
        distance_figure(by_distance, scenario, distance_figure_path),
    ]
