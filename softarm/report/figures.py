"""Figures of the report (matplotlib, Agg backend; one PNG per function)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import polars as pl

from softarm.atomic import atomic_write
from softarm.config import ARCHS, BASELINES
from softarm.paper_data import METRIC_LABELS, METRICS, POLICY_OF_ARCH, paper_tables
from softarm.stats import bootstrap_ci, wilson_interval

COLORS = {
    "ppo": "tab:blue",
    "mappo": "tab:orange",
    "ippo": "tab:purple",
    "mappo_nomsg": "tab:brown",
    "random": "tab:gray",
    "scripted": "tab:green",
}
LABELS = {
    "ppo": "Centralised PPO",
    "mappo": "Distributed MAPPO",
    "ippo": "IPPO (no messages, local critics)",
    "mappo_nomsg": "MAPPO without messages",
    "random": "Random",
    "scripted": "Scripted",
}
SCENARIO_LABELS = {"nominal": "S1 nominal", "disturbance": "S2 disturbance", "actuator_failure": "S3 actuator failure"}


def _save(fig: plt.Figure, out: Path) -> Path:
    out = atomic_write(out, lambda handle: fig.savefig(handle, format="png", dpi=120, bbox_inches="tight"))
    plt.close(fig)
    return out


def error_bars(estimate, low, high) -> np.ndarray:
    """matplotlib's ``yerr`` (2, N) of intervals [low, high] around ``estimate``, clamped at zero.

    Every interval here contains its estimate, but computed in floats a bound can sit an ulp on the
    wrong side of it, and matplotlib rejects a negative error bar (NaN, an absent point, passes).
    """
    estimate, low, high = (np.asarray(v, dtype=np.float64) for v in (estimate, low, high))
    with np.errstate(invalid="ignore"):
        return np.maximum(np.stack([estimate - low, high - estimate]), 0.0)


def _row_bars(cell: list[dict]) -> np.ndarray:
    return error_bars([r["mean"] for r in cell], [r["ci_low"] for r in cell], [r["ci_high"] for r in cell])


def _seed_band(
    frame: pl.DataFrame, column: str, by: str = "update"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per value of ``by``: mean over seeds and a 95 % bootstrap band over seeds (the mean itself for one seed)."""
    rows = []
    for (update,), part in sorted(frame.group_by([by]), key=lambda kv: kv[0]):
        values = part[column].drop_nulls().cast(pl.Float64).to_numpy()
        if values.size == 1:  # one seed: no band to draw, and 10,000 updates would pay for 10,000 bootstraps
            rows.append((update, values[0], values[0], values[0]))
        elif values.size:
            rows.append((update, *bootstrap_ci([values[i : i + 1] for i in range(values.size)], n_boot=200)))
    updates, means, lows, highs = np.array(rows, dtype=np.float64).reshape(-1, 4).T
    return updates, means, lows, highs


def _seeds_per_cell(frame: pl.DataFrame, keys: tuple[str, ...] = ("arch", "n")) -> dict[tuple, int]:
    """Training seeds of each cell of ``frame`` (a band over seeds needs two or more)."""
    if frame.is_empty():
        return {}
    counts = frame.group_by(list(keys)).agg(pl.col("seed").n_unique().alias("_seeds"))
    return {tuple(row[k] for k in keys): row["_seeds"] for row in counts.iter_rows(named=True)}


def seed_band_note(counts) -> str:
    """What a figure's title says of its bands over seeds, from its cells' seed counts."""
    counts = sorted(set(counts))
    if not counts or counts[-1] < 2:
        return "one training per cell: no band between trainings"
    if counts[0] == counts[-1]:
        return f"bands: 95 % CI over {counts[0]} seeds"
    many = [c for c in counts if c >= 2]
    spread = f"{many[0]} seeds" if many[0] == many[-1] else f"{many[0]}-{many[-1]} seeds"
    if counts[0] < 2:
        return f"bands: 95 % CI over {spread}; none where a cell has one training"
    return f"bands: 95 % CI over {spread}"


REFERENCE = "scripted"
REFERENCE_LABEL = "Scripted (reference)"


def scripted_success(episodes: pl.DataFrame | None, scenario: str = "nominal") -> dict[int, float]:
    """Success (%) of the scripted controller per n in ``scenario`` (its final episodes; empty
    when ``episodes`` is None or holds none): the reference line of the figures that rank learners."""
    if episodes is None or episodes.is_empty():
        return {}
    part = episodes.filter((pl.col("arch") == REFERENCE) & (pl.col("scenario") == scenario))
    rates = part.group_by("n").agg(pl.col("success").cast(pl.Float64).mean())
    return {int(n): 100.0 * float(rate) for n, rate in rates.iter_rows()}


def scripted_reference(episodes: pl.DataFrame | None) -> dict[tuple[str, int], float]:
    """(scenario, n) -> the scripted controller's success (%) in its final episodes: the
    ``reference`` of :func:`per_seed` (empty when the episodes hold no scripted ones)."""
    if episodes is None or episodes.is_empty():
        return {}
    return {
        (scenario, n): value
        for scenario in sorted(set(episodes["scenario"].to_list()))
        for n, value in scripted_success(episodes, scenario).items()
    }


def _reference_line(ax, y: float, x0: float | None = None, x1: float | None = None, label: bool = True) -> None:
    """The scripted controller's value as a dashed line across ``ax`` (or from x0 to x1)."""
    style = {"color": COLORS[REFERENCE], "linestyle": "--", "linewidth": 1.2, "zorder": 1}
    name = REFERENCE_LABEL if label else "_nolegend_"
    if x0 is None:
        ax.axhline(y, label=name, **style)
    else:
        ax.plot([x0, x1], [y, y], label=name, **style)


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
    seeds = _seeds_per_cell(training)
    reference = scripted_success(scripted)
    fig, axes = plt.subplots(3, len(ns), figsize=(3.2 * len(ns), 8), squeeze=False, sharex="col", sharey="row")
    for j, n in enumerate(ns):
        for arch in ARCHS:
            color = COLORS[arch]
            train = training.filter((pl.col("n") == n) & (pl.col("arch") == arch)).sort("seed", "update")
            for i, column in enumerate(("mean_return", "entropy")):
                if train.is_empty():
                    continue
                # NaN (an update in which no episode ended) is skipped, not spread over the window.
                values = pl.col(column).fill_nan(None)
                smooth = train.with_columns(values.rolling_mean(window, min_samples=1).over("seed"))
                x, m, lo, hi = _seed_band(smooth, column)
                axes[i, j].plot(x, m, color=color, label=LABELS[arch])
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
            axes[2, j].plot(x, 100 * rate, "o-", color=color, label=LABELS[arch], ms=3)
            axes[2, j].fill_between(x, 100 * band[:, 0], 100 * band[:, 1], color=color, alpha=0.2)
        if n in reference:
            _reference_line(axes[2, j], reference[n])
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
    return _save(fig, out)


def metric_vs_n(rows: list[dict], out: Path) -> Path:
    """Each metric vs n per scenario, with 95 % CIs, learners and baselines; a metric's row shares its y-axis."""
    scenarios = [s for s in SCENARIO_LABELS if any(r["scenario"] == s for r in rows)]
    fig, axes = plt.subplots(
        len(METRICS), len(scenarios), figsize=(4 * len(scenarios), 11), squeeze=False, sharey="row"
    )
    for j, scenario in enumerate(scenarios):
        for i, metric in enumerate(METRICS):
            ax = axes[i, j]
            for arch in (*ARCHS, *reversed(BASELINES)):
                cell = sorted(
                    (r for r in rows if r["scenario"] == scenario and r["metric"] == metric and r["arch"] == arch),
                    key=lambda r: r["n"],
                )
                if not cell:
                    continue
                x = np.array([r["n"] for r in cell])
                m = np.array([r["mean"] for r in cell])
                ax.errorbar(
                    x,
                    m,
                    yerr=_row_bars(cell),
                    marker="o",
                    capsize=3,
                    color=COLORS[arch],
                    label=LABELS[arch],
                    linestyle="-" if arch in ARCHS else "--",
                )
            ax.set_xticks(sorted({r["n"] for r in rows}))
            if i == 0:
                ax.set_title(SCENARIO_LABELS[scenario])
            if j == 0:
                ax.set_ylabel(METRIC_LABELS[metric])
            if i == len(METRICS) - 1:
                ax.set_xlabel("sections n")
    axes[0, 0].legend(fontsize=8)
    return _save(fig, out)


def paper_comparison(rows: list[dict], out: Path) -> Path:
    """Our Table I (95 % CI) beside the paper's published numbers (± sd where printed)."""
    paper = [r for r in paper_tables() if r["scenario"] == "nominal"]
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4.2 * len(METRICS), 3.6), squeeze=False)
    for i, metric in enumerate(METRICS):
        ax = axes[0, i]
        for arch, policy in POLICY_OF_ARCH.items():  # the paper's two learners only
            ours = sorted(
                (r for r in rows if r["scenario"] == "nominal" and r["metric"] == metric and r["arch"] == arch),
                key=lambda r: r["n"],
            )
            if ours:
                x = np.array([r["n"] for r in ours])
                m = np.array([r["mean"] for r in ours])
                ax.errorbar(
                    x - 0.12,
                    m,
                    yerr=_row_bars(ours),
                    marker="o",
                    capsize=3,
                    color=COLORS[arch],
                    label=f"{LABELS[arch]} (ours)",
                )
            published = sorted(
                (r for r in paper if r["metric"] == metric and r["policy"] == policy), key=lambda r: r["n"]
            )
            x = np.array([r["n"] for r in published])
            m = np.array([r["mean"] for r in published])
            sd = np.array([r["sd"] or 0.0 for r in published])
            ax.errorbar(
                x + 0.12,
                m,
                yerr=sd,
                marker="s",
                mfc="none",
                capsize=3,
                linestyle=":",
                color=COLORS[arch],
                label=f"{LABELS[arch]} (paper)",
            )
        ax.set_title(METRIC_LABELS[metric])
        ax.set_xlabel("sections n")
        ax.set_xticks([2, 3, 4, 6, 8, 12])
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Scenario 1: ours (95 % CI) vs the paper's Table I (± sd)")
    return _save(fig, out)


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
        ax.set_title(f"{LABELS.get(arch, arch)}, n = {n}")
        ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    return _save(fig, out)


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
            groups = [g["settling_time"].cast(pl.Float64).to_numpy() * control_dt for _, g in settled.group_by("seed")]
            m, lo, hi = bootstrap_ci(groups, n_boot=500)
            ms.append(m), lows.append(lo), highs.append(hi)
        if not xs:
            continue
        style = "-" if arch in ARCHS else "--"
        ax.errorbar(
            xs,
            ms,
            yerr=error_bars(ms, lows, highs),
            marker="o",
            capsize=3,
            color=COLORS[arch],
            label=LABELS[arch],
            linestyle=style,
        )
        ax2.errorbar(
            xs,
            shares,
            yerr=error_bars(shares, share_lows, share_highs),
            marker="o",
            capsize=3,
            color=COLORS[arch],
            linestyle=style,
        )
    ax.set_xlabel("sections n"), ax.set_ylabel("settling time after impulse [s]")
    ax2.set_xlabel("sections n"), ax2.set_ylabel("episodes that settle (%)")
    ax2.set_ylim(-3, 103)
    ax.legend(fontsize=8)
    fig.suptitle("Scenario 2: recovery from the mid-span impulse (95 % CI)")
    return _save(fig, out)


def improvement(rows: list[dict], out: Path, pair: tuple[str, str] = ("mappo", "ppo")) -> Path:
    """P(X improves on Y) vs n per scenario for ``pair`` = (X, Y), with 95 % bootstrap CIs."""
    from softarm.report.tables import SHORT_NAMES

    x_arch, y_arch = pair
    metrics = ("final_distance", "success_rate")
    fig, axes = plt.subplots(1, len(metrics), figsize=(10, 3.8), squeeze=False, sharey=True)
    for i, metric in enumerate(metrics):
        ax = axes[0, i]
        for scenario in SCENARIO_LABELS:
            cell = sorted(
                (r for r in rows if r["scenario"] == scenario and r["metric"] == metric), key=lambda r: r["n"]
            )
            if not cell:
                continue
            x = np.array([r["n"] for r in cell])
            p = np.array([r[f"p_{x_arch}_better"] for r in cell])
            err = error_bars(p, [r["ci_low"] for r in cell], [r["ci_high"] for r in cell])
            ax.errorbar(x, p, yerr=err, marker="o", capsize=3, label=SCENARIO_LABELS[scenario])
        ax.axhline(0.5, color="k", lw=0.8, ls=":")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("sections n")
        ax.set_title(METRIC_LABELS[metric])
    axes[0, 0].set_ylabel(f"P({SHORT_NAMES[x_arch]} better than {SHORT_NAMES[y_arch]})")
    axes[0, 0].legend(fontsize=8)
    return _save(fig, out)


def per_seed(rows: list[dict], out: Path, reference: dict[tuple[str, int], float] | None = None) -> Path:
    """Each training seed's success vs n, one strip per arch, one panel per scenario (seaborn); the
    panels share their y-axis. ``reference``: (scenario, n) -> the scripted controller's success (%),
    drawn as a dashed segment across each n's strips (:func:`scripted_reference`); None: none drawn."""
    import seaborn as sns

    frame = pl.DataFrame(rows).with_columns(pl.col("arch").replace_strict(LABELS).alias("policy")).to_pandas()
    scenarios = [s for s in SCENARIO_LABELS if s in set(frame["scenario"])]
    hue_order = [LABELS[a] for a in ARCHS if a in set(frame["arch"])]
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.2 * len(scenarios), 3.6), squeeze=False, sharey=True)
    order = sorted(set(frame["n"]))
    reference = reference or {}
    for ax, scenario in zip(axes[0], scenarios):
        sns.stripplot(
            data=frame[frame["scenario"] == scenario],
            x="n",
            y="success_rate",
            hue="policy",
            hue_order=hue_order,
            palette=[COLORS[a] for a in ARCHS if LABELS[a] in hue_order],
            order=order,
            dodge=True,
            jitter=0.15,
            size=6,
            alpha=0.8,
            ax=ax,
        )
        drawn = [(k, reference[(scenario, n)]) for k, n in enumerate(order) if (scenario, n) in reference]
        for index, (k, value) in enumerate(drawn):  # strips sit at 0, 1, ... in the order of n
            _reference_line(ax, value, k - 0.45, k + 0.45, label=index == 0)
        ax.set_title(SCENARIO_LABELS[scenario])
        ax.set_xlabel("sections n")
        ax.set_ylabel("success per seed (%)")
        ax.set_ylim(-3, 103)
        if ax is not axes[0, 0]:
            ax.get_legend().remove()
    axes[0, 0].legend(fontsize=8, title=None)
    dashed = "; dashed: scripted controller" if reference else ""
    fig.suptitle(f"Success of each training seed (final checkpoint{dashed})")
    return _save(fig, out)


def training_cost(rows: list[dict], out: Path) -> Path:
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
                color=COLORS.get(arch),
                label=LABELS.get(arch, arch),
            )
            ax.set_ylabel(label)
    for ax in axes:
        ax.set_xticks(np.arange(len(ns)), [str(n) for n in ns])
        ax.set_xlabel("sections n")
    axes[0].legend(fontsize=8)
    return _save(fig, out)


def performance_profiles_figure(
    profiles: dict[tuple[str, str], dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]],
    taus: dict[str, np.ndarray],
    out: Path,
) -> Path:
    """rliable's performance profiles: per scenario (columns) and metric (rows), the fraction of
    runs x n beating each threshold, per arch, with 95 % bands (softarm.report.aggregate)."""
    scenarios = [s for s in SCENARIO_LABELS if any(key[0] == s for key in profiles)]
    metrics = list(taus)
    fig, axes = plt.subplots(
        len(metrics), len(scenarios), figsize=(4 * len(scenarios), 3.4 * len(metrics)), squeeze=False, sharey="row"
    )
    for j, scenario in enumerate(scenarios):
        for i, metric in enumerate(metrics):
            ax = axes[i, j]
            x = 100 * taus[metric] if metric == "success_rate" else taus[metric]
            for arch, (profile, low, high) in profiles[(scenario, metric)].items():
                ax.plot(x, profile, color=COLORS[arch], label=LABELS[arch])
                ax.fill_between(x, low, high, color=COLORS[arch], alpha=0.2)
            ax.set_ylim(-0.02, 1.02)
            ax.set_xlabel("success threshold tau (%)" if metric == "success_rate" else "distance threshold tau (m)")
            if i == 0:
                ax.set_title(SCENARIO_LABELS[scenario])
            if j == 0:
                ax.set_ylabel(
                    "fraction of runs with success > tau"
                    if metric == "success_rate"
                    else "fraction of runs with distance < tau"
                )
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Performance profiles over runs (seeds x n), rliable; bands: 95 % stratified bootstrap")
    return _save(fig, out)


def sample_efficiency_figure(scores: pl.DataFrame, level: float, out: Path) -> Path:
    """Checkpoint success and final distance against env steps, per n (columns) and arch, the
    mean over training seeds with a 95 % bootstrap band over them in cells of two or more seeds
    (the title says which; softarm.report.sample_efficiency). A row shares its y-axis."""
    ns = sorted(set(scores["n"].to_list()))
    seeds = _seeds_per_cell(scores)
    fig, axes = plt.subplots(2, len(ns), figsize=(3.2 * len(ns), 6), squeeze=False, sharex="col", sharey="row")
    for j, n in enumerate(ns):
        for arch in ARCHS:
            cell = scores.filter((pl.col("n") == n) & (pl.col("arch") == arch))
            if cell.is_empty():
                continue
            for i, (column, scale) in enumerate((("success_rate", 100.0), ("final_distance", 1.0))):
                x, m, lo, hi = _seed_band(cell, column, by="env_steps")
                axes[i, j].plot(x / 1e6, scale * m, "o-", ms=2.5, color=COLORS[arch], label=LABELS[arch])
                if seeds[(arch, n)] >= 2:  # one seed has no spread between trainings to draw
                    axes[i, j].fill_between(x / 1e6, scale * lo, scale * hi, color=COLORS[arch], alpha=0.2)
        axes[0, j].axhline(100 * level, color="0.6", linestyle=":", linewidth=1)
        axes[0, j].set_title(f"n = {n}")
        axes[1, j].set_xlabel("env steps (millions)")
    axes[0, 0].set_ylim(-3, 103)  # shared by the row: a rate in %
    axes[0, 0].set_ylabel("checkpoint success (%)")
    axes[1, 0].set_ylabel("final distance (m)")
    axes[0, 0].legend(fontsize=8)
    note = seed_band_note(seeds.values())
    fig.suptitle(f"Sample efficiency, nominal (dotted: {100 * level:.0f} %; {note})")
    return _save(fig, out)


def log_std_figure(rows: pl.DataFrame, out: Path) -> Path:
    """Log-std per action dimension against update, one panel per n: each dimension a thin line,
    the mean over dimensions a thick one, per arch (softarm.report.exploration)."""
    ns = sorted(set(rows["n"].to_list()))
    fig, axes = plt.subplots(1, len(ns), figsize=(3.4 * len(ns), 3.4), squeeze=False, sharey=True)
    for j, n in enumerate(ns):
        ax = axes[0, j]
        for arch in ARCHS:
            cell = rows.filter((pl.col("n") == n) & (pl.col("arch") == arch))
            for _, part in cell.group_by(["seed", "dim"]):
                part = part.sort("update")
                ax.plot(part["update"], part["log_std"], color=COLORS[arch], alpha=0.25, linewidth=0.6)
            if not cell.is_empty():
                mean = cell.group_by("update").agg(pl.col("log_std").mean()).sort("update")
                ax.plot(mean["update"], mean["log_std"], color=COLORS[arch], linewidth=2, label=LABELS[arch])
        ax.set_title(f"n = {n}")
        ax.set_xlabel("update")
    axes[0, 0].set_ylabel("log-std of u (pre-tanh)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Exploration noise per action dimension (thin: each dimension and seed; thick: mean)", y=1.03)
    return _save(fig, out)
