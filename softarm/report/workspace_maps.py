"""The workspace analysis's binned views (:mod:`softarm.report.workspace`), each with its figure,
and what the analysis shares.

- :func:`success_map`: per (arch, n) and (theta, phi) bin, the mean over trainings of each
  training's success rate in the bin (:func:`success_map_figure`: one heatmap per learner and n);
- :func:`success_by_distance`: per (arch, n) and bin of the target's distance from the rest tip
  (the straight rod's, (L, 0, 0)), the same mean over trainings with its bootstrap band over them
  (:func:`distance_figure`, the scripted controller as the reference line).

A training's success in a bin is over its episodes whose target falls in it: evaluation targets
are drawn per episode, so a bin of a small evaluation holds few (its count is in the CSV).

Shared with the summary: the episodes' target columns and their check (:func:`check_targets`),
and what a run is (:data:`RUN_KEYS`); the mean over runs with its interval is
:func:`softarm.stats.run_mean_ci`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.config import ARCHS
from softarm.envs.task import arc_tip
from softarm.report.labels import POLICIES, REFERENCE, REFERENCE_LABEL, SCENARIOS, legend
from softarm.report.plotting import save_figure, seed_band_note
from softarm.stats import run_mean_ci

TARGET_COLUMNS = ("target_x", "target_y", "target_z", "target_theta", "target_phi")
"""The episodes' columns the analysis reads the targets from (null in a fixed-target lake)."""
RUN_KEYS = ("scenario", "arch", "n", "seed")
"""A run: one training (a baseline's one evaluation) in one scenario."""
THETA_BINS = 6
PHI_BINS = 8
DISTANCE_BINS = 6


def check_targets(episodes: pl.DataFrame) -> None:
    """A ValueError naming the first of :data:`TARGET_COLUMNS` that ``episodes`` lack or hold only
    nulls in (a lake of the paper's fixed target)."""
    for column in TARGET_COLUMNS:
        if column not in episodes.columns or episodes[column].null_count() == episodes.height:
            raise ValueError(
                f"the episodes have no {column} (a fixed-target lake?): the workspace analysis needs "
                "episodes of sampled targets (env.task.target_mode: sampled)"
            )


def family_edges(
    theta_range: Sequence[float], phi_range: Sequence[float], theta_bins: int = THETA_BINS, phi_bins: int = PHI_BINS
) -> tuple[np.ndarray, np.ndarray]:
    """The edges of ``theta_bins`` equal bins over the family's theta range and ``phi_bins`` over
    its phi range [rad]."""
    if theta_bins < 1 or phi_bins < 1:
        raise ValueError(f"theta and phi need at least one bin each, got {theta_bins} and {phi_bins}")
    return np.linspace(*theta_range, theta_bins + 1), np.linspace(*phi_range, phi_bins + 1)


def bin_index(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The bin of each value among ``edges`` (0 .. len(edges) - 2); the upper edge belongs to the
    last bin, a value outside the edges to the nearest end bin."""
    index = np.searchsorted(edges, np.asarray(values, dtype=np.float64), side="right") - 1
    return np.clip(index, 0, len(edges) - 2)


def _wrapped_phi(phi: np.ndarray, phi_range: Sequence[float]) -> np.ndarray:
    """phi in the family's range where it spans a full turn (an angle and itself plus 2 pi alike)."""
    low, high = phi_range
    if math.isclose(high - low, 2 * math.pi):
        return low + np.mod(phi - low, 2 * math.pi)
    return phi


def _bin_success(
    episodes: pl.DataFrame, bins: dict[str, np.ndarray], n_boot: int | None = None, seed: int = 0
) -> list[dict]:
    """Per (scenario, arch, n) and bin (the columns of ``bins``: each episode's bin index): each run's
    success rate in the bin, averaged over the runs with episodes in it; with ``n_boot``, its 95 %
    percentile-bootstrap interval over those runs (None for one run)."""
    names = list(bins)
    frame = episodes.with_columns(pl.Series(name, values) for name, values in bins.items())
    per_run = (
        frame.group_by([*RUN_KEYS, *names])
        .agg(pl.len().alias("episodes"), pl.col("success").cast(pl.Float64).mean().alias("rate"))
        .sort([*RUN_KEYS, *names])
    )
    rows = []
    for key, part in sorted(per_run.group_by(["scenario", "arch", "n", *names]), key=lambda kv: kv[0]):
        rates = part["rate"].to_numpy()
        row = dict(zip(["scenario", "arch", "n", *names], key))
        if n_boot is None:
            row["success_rate"], low, high = float(rates.mean()), None, None
        else:
            row["success_rate"], low, high = run_mean_ci(rates, n_boot, seed=seed)
            row["low"], row["high"] = low, high
        row["runs"], row["episodes"] = len(rates), int(part["episodes"].sum())
        rows.append(row)
    return rows


def success_map(episodes: pl.DataFrame, theta_edges: np.ndarray, phi_edges: np.ndarray, phi_range=None) -> list[dict]:
    """Per (scenario, arch, n) and (theta, phi) bin: ``success_rate`` the mean over runs (trainings)
    of each run's success rate over its episodes whose target falls in the bin, ``runs`` and
    ``episodes`` behind it, and the bin's ``theta_low``/``theta_high``/``phi_low``/``phi_high`` [rad].
    A bin without episodes has no row."""
    check_targets(episodes)
    phi_range = (phi_edges[0], phi_edges[-1]) if phi_range is None else phi_range
    theta = episodes["target_theta"].cast(pl.Float64).to_numpy()
    phi = _wrapped_phi(episodes["target_phi"].cast(pl.Float64).to_numpy(), phi_range)
    rows = _bin_success(episodes, {"theta_bin": bin_index(theta, theta_edges), "phi_bin": bin_index(phi, phi_edges)})
    for row in rows:
        i, j = row["theta_bin"], row["phi_bin"]
        row.update(
            theta_low=theta_edges[i], theta_high=theta_edges[i + 1], phi_low=phi_edges[j], phi_high=phi_edges[j + 1]
        )
    return rows


def rest_distance(targets: np.ndarray, length: float) -> np.ndarray:
    """|target - rest tip| [m] of targets [..., 3]: the rest tip is the straight rod's, arc_tip(0, ., L) = (L, 0, 0)."""
    rest = arc_tip(0.0, 0.0, length)
    return np.linalg.norm(np.asarray(targets, dtype=np.float64) - rest, axis=-1)


def distance_edges(theta_range: Sequence[float], length: float, bins: int = DISTANCE_BINS) -> np.ndarray:
    """``bins`` equal bins [m] of the distance from the rest tip over the family: from the least
    bent target's to the most bent one's (the distance grows with theta and does not depend on phi)."""
    if bins < 1:
        raise ValueError(f"the distance needs at least one bin, got {bins}")
    ends = rest_distance(arc_tip(np.asarray(theta_range, dtype=np.float64), 0.0, length), length)
    return np.linspace(ends[0], ends[1], bins + 1)


def success_by_distance(
    episodes: pl.DataFrame, edges: np.ndarray, length: float, n_boot: int = 1000, seed: int = 0
) -> list[dict]:
    """Per (scenario, arch, n) and bin of the target's distance from the rest tip: ``success_rate``
    the mean over runs of each run's success rate in the bin with ``low``/``high`` its 95 %
    percentile-bootstrap interval over the runs (None for one run: one training, or a baseline),
    ``runs``, ``episodes`` and the bin's ``distance_low``/``distance_high`` [m]."""
    check_targets(episodes)
    targets = episodes.select("target_x", "target_y", "target_z").cast(pl.Float64).to_numpy()
    index = bin_index(rest_distance(targets, length), edges)
    rows = _bin_success(episodes, {"distance_bin": index}, n_boot=n_boot, seed=seed)
    for row in rows:
        row.update(distance_low=edges[row["distance_bin"]], distance_high=edges[row["distance_bin"] + 1])
    return rows


MAP_FIELDS = (
    "scenario",
    "arch",
    "n",
    "theta_bin",
    "phi_bin",
    "theta_low",
    "theta_high",
    "phi_low",
    "phi_high",
    "success_rate",
    "runs",
    "episodes",
)
DISTANCE_FIELDS = (
    "scenario",
    "arch",
    "n",
    "distance_bin",
    "distance_low",
    "distance_high",
    "success_rate",
    "low",
    "high",
    "runs",
    "episodes",
)


def _figure_archs(rows: list[dict]) -> list[str]:
    """The learners in ``rows``, then the scripted controller (random is left out: it never succeeds)."""
    present = {r["arch"] for r in rows}
    return [a for a in (*ARCHS, REFERENCE) if a in present]


def success_map_figure(
    rows: list[dict], theta_edges: np.ndarray, phi_edges: np.ndarray, scenario: str, out: Path
) -> Path:
    """Success (%) over (phi, theta) bins in ``scenario``: a heatmap per learner (rows, the scripted
    controller last) and n (columns), on one colour scale; a blank bin has no episodes."""
    part = [r for r in rows if r["scenario"] == scenario]
    archs, ns = _figure_archs(part), sorted({r["n"] for r in part})
    if not archs:
        raise ValueError(f"no learner or scripted episodes in the scenario {scenario!r}")
    fig, axes = plt.subplots(
        len(archs),
        len(ns),
        figsize=(2.8 * len(ns) + 1.2, 2.3 * len(archs) + 0.6),
        squeeze=False,
        sharex=True,
        sharey=True,
        layout="constrained",  # room for the two-line title above the panels' own
    )
    image = None
    for i, arch in enumerate(archs):
        for j, n in enumerate(ns):
            grid = np.full((len(theta_edges) - 1, len(phi_edges) - 1), np.nan)
            for r in part:
                if r["arch"] == arch and r["n"] == n:
                    grid[r["theta_bin"], r["phi_bin"]] = 100 * r["success_rate"]
            ax = axes[i, j]
            image = ax.pcolormesh(phi_edges, theta_edges, np.ma.masked_invalid(grid), cmap="viridis", vmin=0, vmax=100)
            if i == 0:
                ax.set_title(f"n = {n}")
            if j == 0:
                ax.set_ylabel(f"{legend(arch)}\ntheta (rad)")
            if i == len(archs) - 1:
                ax.set_xlabel("phi (rad)")
    fig.colorbar(image, ax=axes, label="success (%), mean over trainings", shrink=0.8)
    label = SCENARIOS[scenario].label if scenario in SCENARIOS else scenario
    fig.suptitle(
        f"Success over the workspace, {label}\nper (theta, phi) bin: the mean over trainings of each one's success"
    )
    return save_figure(fig, out)


def distance_figure(rows: list[dict], scenario: str, out: Path) -> Path:
    """Success (%) against the target's distance from the rest tip (mm, bin centres) in ``scenario``:
    one panel per n, a line per learner (mean over trainings, 95 % bootstrap band over them), the
    scripted controller dashed."""
    part = [r for r in rows if r["scenario"] == scenario]
    archs, ns = _figure_archs(part), sorted({r["n"] for r in part})
    if not archs:
        raise ValueError(f"no learner or scripted episodes in the scenario {scenario!r}")
    fig, axes = plt.subplots(1, len(ns), figsize=(4 * len(ns), 3.8), squeeze=False, sharey=True, layout="constrained")
    trainings = {}
    for ax, n in zip(axes[0], ns):
        for arch in archs:
            cell = sorted((r for r in part if r["arch"] == arch and r["n"] == n), key=lambda r: r["distance_bin"])
            if not cell:
                continue
            x = np.array([500 * (r["distance_low"] + r["distance_high"]) for r in cell])
            y = np.array([100 * r["success_rate"] for r in cell])
            if arch == REFERENCE:
                style = {"color": POLICIES[REFERENCE].colour, "linestyle": "--", "linewidth": 1.2}
                ax.plot(x, y, label=REFERENCE_LABEL, **style)
                continue
            ax.plot(x, y, marker="o", markersize=3, color=POLICIES[arch].colour, label=POLICIES[arch].legend)
            trainings[(arch, n)] = max(r["runs"] for r in cell)
            if any(r["low"] is not None for r in cell):
                low = [100 * (r["success_rate"] if r["low"] is None else r["low"]) for r in cell]
                high = [100 * (r["success_rate"] if r["high"] is None else r["high"]) for r in cell]
                ax.fill_between(x, low, high, color=POLICIES[arch].colour, alpha=0.2)
        ax.set_title(f"n = {n}")
        ax.set_xlabel("target's distance from the rest tip (mm)")
        ax.set_ylim(-3, 103)
    axes[0, 0].set_ylabel("success (%)")
    axes[0, 0].legend(fontsize=8)
    label = SCENARIOS[scenario].label if scenario in SCENARIOS else scenario
    note = seed_band_note(trainings.values())
    fig.suptitle(f"Success vs the target's distance from the rest tip, {label}\nmean over trainings; {note}")
    return save_figure(fig, out)
