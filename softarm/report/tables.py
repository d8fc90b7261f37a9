"""The paper's Tables I and II for our runs, MAPPO vs PPO, and the training cost.

Each summary row is one (scenario, metric, policy, n) cell: the mean, the sd over episodes
(what the paper prints after ±), and a 95 % interval (two-level bootstrap over seeds and
episodes; Wilson for success rates, which are in percent as in the paper). Beside the paper's
metrics the tables give the force saturation (the share of applied force components at the
box's edge) and rank the learners against the scripted controller.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
from pathlib import Path

import numpy as np
import polars as pl

from softarm.atomic import write_text
from softarm.config import ARCH_PAIRS, ARCHS
from softarm.lake.query import summarize, unique_episodes
from softarm.paper_data import METRIC_LABELS, METRICS, POLICY_LABELS, POLICY_OF_ARCH
from softarm.report.data import seed_groups
from softarm.stats import (
    bootstrap_ci,
    crossover_distribution,
    mean_difference,
    probability_of_improvement,
    wilson_interval,
)

COLUMN_OF_METRIC = {
    "action_magnitude": "mean_action_magnitude",
    "final_distance": "final_distance",
    "episode_length": "episode_length",
    "success_rate": "success",
}
DECIMALS = {"action_magnitude": 2, "final_distance": 4, "episode_length": 1, "success_rate": 2, "saturation": 1}
"""Digits the paper prints for each metric (saturation, ours: one)."""
TABLE_METRICS = (*METRICS, "saturation")
"""The tables' rows: the paper's, then the force saturation beside the action magnitude's scale."""
REFERENCE = "scripted"
"""The controller the tables rank the learners against (a row under theirs)."""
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

    Mean, sd (ddof 1) and the Wilson interval come from :func:`softarm.lake.query.summarize`, the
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
            if metric == "success_rate":
                mean, sd, method = 100 * summary["success_rate"], None, "wilson"
                low, high = 100 * summary["success_low"], 100 * summary["success_high"]
            elif metric == "saturation":  # recorded since a later version: old episodes have none
                known = cell.filter(pl.col("saturation").is_not_null())
                if known.is_empty():
                    continue
                percent = [100 * g for g in seed_groups(known, "saturation")]
                mean, low, high = bootstrap_ci(percent, n_boot=n_boot)
                sd, method = float(np.concatenate(percent).std(ddof=1)) if known.height > 1 else None, "bootstrap"
                episodes_used, seeds_used = known.height, len(percent)
            else:
                column = COLUMN_OF_METRIC[metric]
                _, low, high = bootstrap_ci(seed_groups(cell, column), n_boot=n_boot)
                mean, sd, method = summary[f"{metric}_mean"], summary[f"{metric}_sd"], "bootstrap"
            rows.append(
                {
                    "scenario": scenario,
                    "metric": metric,
                    "arch": arch,
                    "policy": POLICY_OF_ARCH.get(arch, arch),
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


def _cell_text(row: dict | None, metric: str, with_ci: bool = True) -> str:
    if row is None:
        return "–"
    d = DECIMALS[metric]
    text = f"{row['mean']:.{d}f}"
    if row["sd"] is not None and metric in ("final_distance", "episode_length", "saturation"):
        text += f" ± {row['sd']:.{d}f}"
    if with_ci and row["arch"] != REFERENCE:  # the reference's episodes are one episode repeated
        text += f" [{row['ci_low']:.{d}f}, {row['ci_high']:.{d}f}]"
    return text


def _index(rows: list[dict]) -> dict[tuple, dict]:
    return {(r["scenario"], r["metric"], r["arch"], r["n"]): r for r in rows}


def table_layout(rows: list[dict], columns: list[tuple[str, int]]) -> list[list[str]]:
    """The paper's body: per metric a Centralised and a Distributed line, then the scripted
    reference's; one column per (scenario, n). A metric no cell has (saturation in a lake that
    predates it) has no lines."""
    index = _index(rows)
    archs = [arch for arch in (*ARCHS, REFERENCE) if any(r["arch"] == arch for r in rows)]
    body = []
    for metric in TABLE_METRICS:
        if not any(r["metric"] == metric for r in rows):
            continue
        for arch in archs:
            body.append(
                [METRIC_LABELS[metric], POLICY_LABELS[POLICY_OF_ARCH.get(arch, arch)]]
                + [_cell_text(index.get((s, metric, arch, n)), metric) for s, n in columns]
            )
    return body


SCENARIO_TITLES = {"nominal": "Scenario 1", "disturbance": "Scenario 2", "actuator_failure": "Scenario 3"}


def table_caption(rows: list[dict]) -> str:
    """What the cells hold, and what their intervals measure, for the learner rows ``rows``."""
    learners = [r for r in rows if r["arch"] in ARCHS and r["metric"] == "success_rate"]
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


def write_markdown(
    path: Path, title: str, columns: list[tuple[str, int]], body: list[list[str]], caption: str = ""
) -> None:
    header = ["Metric", "Policy"] + [f"{SCENARIO_TITLES[s]} n={n}" for s, n in columns]
    lines = [
        f"**{title}** {caption}".rstrip(),
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    write_text(path, "\n".join(lines) + "\n")


def _tex_escape(text: str) -> str:
    return text.replace("%", r"\%").replace("±", r"$\pm$").replace("–", "--")


def write_latex(path: Path, caption: str, columns: list[tuple[str, int]], body: list[list[str]]) -> None:
    scenarios = list(dict.fromkeys(s for s, _ in columns))
    spec = "|c|c|" + "|".join("c" * sum(1 for s, _ in columns if s == sc) for sc in scenarios) + "|"
    lines = [
        r"\begin{table*}[ht]",
        r"\centering",
        rf"\caption{{{caption}}}",
        r"\resizebox{\textwidth}{!}{",
        rf"\begin{{tabular}}{{{spec}}}",
        r"\hline",
        r"\multirow{2}{*}{\textbf{Metric}} & \multirow{2}{*}{\textbf{Policy}} & "
        + " & ".join(
            rf"\multicolumn{{{sum(1 for s, _ in columns if s == sc)}}}{{c|}}{{\textbf{{{SCENARIO_TITLES[sc]} ($n$)}}}}"
            for sc in scenarios
        )
        + r" \\",
        " & & " + " & ".join(rf"\textbf{{{n}}}" for _, n in columns) + r" \\ \hline",
    ]
    for _, group in itertools.groupby(body, key=lambda row: row[0]):  # one block per metric, a row per arch
        group = list(group)
        for j, row in enumerate(group):
            label = rf"\multirow{{{len(group)}}}{{*}}{{\textbf{{{_tex_escape(row[0])}}}}}" if j == 0 else ""
            end = r" \\ \hline" if j == len(group) - 1 else r" \\"
            lines.append(label + " & " + " & ".join(_tex_escape(c) for c in row[1:]) + end)
    lines += [r"\end{tabular}", "}", r"\end{table*}"]
    write_text(path, "\n".join(lines) + "\n")


def write_csv(path: Path, rows: list[dict], fields: tuple[str, ...] = SUMMARY_FIELDS) -> None:
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=list(fields), extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    write_text(path, buffer.getvalue())


def scenario_table(rows: list[dict], which: str, ns: list[int]) -> tuple[list[tuple[str, int]], str]:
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
    """Per (scenario, arch, n): the training seeds whose mean-action episode succeeds, k of S, as
    table rows (metric ``mean_action_success``: the fraction, with a Wilson interval over seeds)."""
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
                "policy": POLICY_OF_ARCH.get(arch, arch),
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
        [MEAN_ACTION_LABEL, POLICY_LABELS[POLICY_OF_ARCH.get(arch, arch)]]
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
    columns, caption = scenario_table(rows, which, ns)
    scenarios = {s for s, _ in columns}
    body = table_layout(rows, columns)
    if mean_action:
        mean_action = [r for r in mean_action if r["scenario"] in scenarios]
        body += mean_action_layout(mean_action, columns)
        rows = rows + mean_action
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [out_stem.with_suffix(s) for s in (".md", ".tex", ".csv")]
    write_markdown(paths[0], caption, columns, body, table_caption([r for r in rows if r["scenario"] in scenarios]))
    write_latex(paths[1], caption, columns, body)
    write_csv(paths[2], [r for r in rows if r["scenario"] in scenarios])
    return paths


PAIR = ARCH_PAIRS[0]
"""The default (X, Y) of :func:`improvement`: does distributed MAPPO improve on centralised PPO."""
SHORT_NAMES = {"ppo": "PPO", "mappo": "MAPPO", "ippo": "IPPO", "mappo_nomsg": "MAPPO without messages"}
DESCRIPTIONS = {
    "ppo": "centralised PPO",
    "mappo": "distributed MAPPO",
    "ippo": "independent PPO (IPPO: local critics, no messages)",
    "mappo_nomsg": "MAPPO without messages",
}


SUCCESS_TIE_PP = 1.0
"""Success-rate differences below this many percentage points count as ties."""
EFFECT_UNITS = {"final_distance": ("mm", 1000.0), "success_rate": ("pp", 100.0)}
"""The unit of each episode-level difference, and its factor from the lake's (metres, a rate)."""


def improvement_fields(x: str, y: str) -> tuple[str, ...]:
    """The CSV columns of :func:`improvement` for the pair (X, Y) (for the default pair, p_mappo_better)."""
    return (
        "scenario",
        "metric",
        "n",
        f"p_{x}_better",
        "ci_low",
        "ci_high",
        "difference",
        "difference_low",
        "difference_high",
        "unit",
        "verdict",
        f"episodes_{y}",
        f"episodes_{x}",
        f"seeds_{y}",
        f"seeds_{x}",
    )


def effect_verdict(metric: str, difference: float, low: float, high: float) -> str:
    """What the difference X - Y says: ``X better``, ``Y better``, ``tie`` (a success difference
    below SUCCESS_TIE_PP) or ``unresolved`` (its interval holds 0)."""
    if metric == "success_rate" and abs(difference) < SUCCESS_TIE_PP:
        return "tie"
    if low <= 0.0 <= high:
        return "unresolved"
    better = difference > 0 if metric == "success_rate" else difference < 0
    return "X better" if better else "Y better"


def improvement(
    episodes: pl.DataFrame, n_boot: int = 1000, pair: tuple[str, str] = PAIR
) -> tuple[list[dict], list[dict]]:
    """Per (scenario, n), for ``pair`` = (X, Y), two learners of ``ARCHS``: the episode-level
    P(an episode of X ends closer than, or succeeds where, an episode of Y does; ties 1/2), the
    difference of the means X - Y in mm or percentage points with its verdict
    (:func:`effect_verdict`), and the crossover n.

    Intervals are two-level bootstraps (training seeds, then their episodes): with one training
    per cell they hold that training's episode spread only. The crossover is the smallest n from
    which P > 1/2 at every larger n; its uncertainty is the share of bootstrap draws per value.
    """
    x_arch, y_arch = pair
    rows, crossings = [], []
    for (scenario,), part in sorted(episodes.filter(pl.col("arch").is_in(pair)).group_by(["scenario"])):
        for metric, column, lower in (("final_distance", "final_distance", True), ("success_rate", "success", False)):
            ns, xs, ys = [], [], []
            for n in sorted(part["n"].unique().to_list()):
                x_part = part.filter((pl.col("n") == n) & (pl.col("arch") == x_arch))
                y_part = part.filter((pl.col("n") == n) & (pl.col("arch") == y_arch))
                if x_part.is_empty() or y_part.is_empty():
                    continue
                x, y = seed_groups(x_part, column), seed_groups(y_part, column)
                p, low, high = probability_of_improvement(x, y, lower_is_better=lower, n_boot=n_boot)
                unit, factor = EFFECT_UNITS[metric]
                diff, diff_low, diff_high = (factor * v for v in mean_difference(x, y, n_boot=n_boot))
                rows.append(
                    {
                        "scenario": scenario,
                        "metric": metric,
                        "n": int(n),
                        f"p_{x_arch}_better": p,
                        "ci_low": low,
                        "ci_high": high,
                        "difference": diff,
                        "difference_low": diff_low,
                        "difference_high": diff_high,
                        "unit": unit,
                        "verdict": effect_verdict(metric, diff, diff_low, diff_high),
                        f"episodes_{y_arch}": y_part.height,
                        f"episodes_{x_arch}": x_part.height,
                        f"seeds_{y_arch}": len(y),
                        f"seeds_{x_arch}": len(x),
                    }
                )
                ns.append(int(n)), xs.append(x), ys.append(y)
            if ns:
                point, dist = crossover_distribution(ns, xs, ys, lower_is_better=lower, n_boot=max(100, n_boot // 2))
                crossings.append(
                    {
                        "scenario": scenario,
                        "metric": metric,
                        "crossover_n": point,
                        "bootstrap": {("none" if k is None else str(k)): v for k, v in dist.items()},
                    }
                )
    return rows, crossings


def write_improvement(
    rows: list[dict], crossings: list[dict], out_stem: Path, pair: tuple[str, str] = PAIR
) -> list[Path]:
    x, y = pair
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    md, csv_path = out_stem.with_suffix(".md"), out_stem.with_suffix(".csv")
    write_csv(csv_path, rows, improvement_fields(x, y))
    one_training = all(r[f"seeds_{x}"] == 1 and r[f"seeds_{y}"] == 1 for r in rows)
    spread = (
        "One training each: every interval holds the spread of these two trainings' episodes, not the "
        "spread between trainings, which is far larger (docs/results/precision.md)."
        if one_training
        else "Intervals: 95 %, two-level bootstrap (training seeds, then their episodes)."
    )
    lines = [
        f"**Episode-level comparison of {DESCRIPTIONS[x]} (X) with {DESCRIPTIONS[y]} (Y).** "
        "P(X better): the probability that an episode of X ends closer to the target than an episode "
        "of Y (final distance), or succeeds where it fails (success), a tie counting 1/2: the "
        "Mann-Whitney statistic over all pairs of their episodes. Difference: mean of X - mean of Y, "
        f"in mm or percentage points; a success difference below {SUCCESS_TIE_PP:g} pp is a tie, and "
        f"'unresolved' means its interval holds 0. {spread}",
        "",
        f"| Scenario | Metric | n | P({SHORT_NAMES[x]} better) [95 % CI] | difference X - Y [95 % CI] | verdict |",
        "|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['scenario']} | {r['metric']} | {r['n']} | {r[f'p_{x}_better']:.3f} "
        f"[{r['ci_low']:.3f}, {r['ci_high']:.3f}] | {r['difference']:+.2f} "
        f"[{r['difference_low']:+.2f}, {r['difference_high']:+.2f}] {r['unit']} | {r['verdict']} |"
        for r in rows
    ]
    lines += [
        "",
        f"**Crossover n** (smallest n from which {SHORT_NAMES[x]} wins, P > 1/2, at every larger n; "
        "share of bootstrap draws per value).",
        "",
        "| Scenario | Metric | Crossover n | Bootstrap distribution |",
        "|---|---|---|---|",
    ]
    for c in crossings:
        dist = ", ".join(f"{k}: {v:.2f}" for k, v in sorted(c["bootstrap"].items(), key=lambda kv: -kv[1]))
        point = "none" if c["crossover_n"] is None else c["crossover_n"]
        lines.append(f"| {c['scenario']} | {c['metric']} | {point} | {dist} |")
    write_text(md, "\n".join(lines) + "\n")
    json_path = out_stem.with_suffix(".json")
    write_text(json_path, json.dumps(crossings, indent=2) + "\n")
    return [md, csv_path, json_path]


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
    md, csv_path = out_stem.with_suffix(".md"), out_stem.with_suffix(".csv")
    write_csv(csv_path, rows, SEED_FIELDS)
    lines = [
        "**Success per training seed** (final checkpoint, % of episodes; [min, max] over seeds). "
        "A wide range marks a cell whose mean hides seeds that failed.",
        "",
        "| Scenario | Arch | n | seeds | success per seed (%) | range (%) |",
        "|---|---|---|---|---|---|",
    ]
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault((row["scenario"], row["arch"], row["n"]), []).append(row)
    for (scenario, arch, n), cell in sorted(cells.items(), key=lambda kv: (kv[0][0], ARCHS.index(kv[0][1]), kv[0][2])):
        rates = [r["success_rate"] for r in sorted(cell, key=lambda r: r["seed"])]
        shown = ", ".join(f"{r['seed']}: {r['success_rate']:.1f}" for r in sorted(cell, key=lambda r: r["seed"]))
        lines.append(f"| {scenario} | {arch} | {n} | {len(cell)} | {shown} | [{min(rates):.1f}, {max(rates):.1f}] |")
    write_text(md, "\n".join(lines) + "\n")
    return [md, csv_path]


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


def read_benchmark(path: Path) -> dict[str, float]:
    """The last line of a Snakemake benchmark TSV (s, max_rss in MB, cpu_time, ...)."""
    lines = [ln for ln in Path(path).read_text().splitlines() if ln.strip()]
    if len(lines) < 2:
        raise ValueError(f"benchmark file {path} holds no measurement")
    header, values = lines[0].split("\t"), lines[-1].split("\t")
    out = {}
    for key, value in zip(header, values):
        try:
            out[key] = float(value)
        except ValueError:
            out[key] = math.nan
    return out


def training_cost(summaries: list[Path], benchmarks: list[Path]) -> list[dict]:
    """Per (arch, n): means over seeds of the training's own timings and of its Snakemake benchmark.

    ``benchmarks[i]`` is the benchmark of the job that wrote ``summaries[i]``.
    """
    if len(summaries) != len(benchmarks):
        raise ValueError(f"{len(summaries)} train summaries but {len(benchmarks)} benchmark files")
    cells: dict[tuple[str, int], list[tuple[dict, dict]]] = {}
    for summary_path, bench_path in zip(summaries, benchmarks):
        summary = json.loads(Path(summary_path).read_text())
        cells.setdefault((summary["arch"], int(summary["n"])), []).append((summary, read_benchmark(bench_path)))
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
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    md, csv_path = out_stem.with_suffix(".md"), out_stem.with_suffix(".csv")
    write_csv(csv_path, rows, COST_FIELDS)
    lines = [
        "**Training cost** per (arch, n), mean over seeds: the training's own timings "
        "(train_summary.json; Train wall sums every part of a resumed training) and the Snakemake "
        "benchmark of the job (start-up included; of a resumed training, its last job only).",
        "",
        "| Arch | n | Seeds | Updates | Env steps | Train wall [s] | Env steps/s | Samples/s | Job wall [s] "
        "| Max RSS [MB] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['arch']} | {r['n']} | {r['seeds']} | {r['updates']} | {r['env_steps']} | "
        f"{r['wall_time_s']:.1f} ± {r['wall_time_s_sd']:.1f} | {r['env_steps_per_s']:.0f} | "
        f"{r['samples_per_s']:.0f} | {r['job_wall_s']:.1f} | {r['job_max_rss_mb']:.0f} |"
        for r in rows
    ]
    write_text(md, "\n".join(lines) + "\n")
    return [md, csv_path]
