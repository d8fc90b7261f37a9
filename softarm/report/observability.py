"""Local observability: do messages recover what an agent loses when it sees only part of the arm?

The study's settings are workflow directories of one grid that differ in ``env.observation``
and ``train.messages`` (``workflow/overrides/local_observability_*.yaml``), each with its own
lake under the plain arch names; the full-observation runs are the ablation's. Each is given a
label of :data:`SETTINGS`. A *run* is one training (setting, arch, n, seed), scored in each
scenario by :func:`softarm.lake.summary.scores` of its final evaluation: the unit of
replication is the training, not the episode.

The questions are one declared family of comparisons, :data:`FAMILY` (X vs Y, each a (setting,
arch)): messages against none at k = 0 and k = 1 (MAPPO vs MAPPO without messages and vs IPPO),
the chain topology against mean field, local MAPPO (both topologies) against full-observation
MAPPO (what local observation costs) and against centralised PPO (how close local talking agents
come to the controller that sees everything), and the controls of the last: full-observation
MAPPO and IPPO against PPO, since per-section learners differ from PPO in more than what they
observe (their actors, their rewards). A comparison whose setting or arch the inputs lack is not
run and is listed as such.

For each comparison and metric (success in pp, final distance in mm, :data:`METRICS`):

- per n, the difference of means over runs, mean over the scenarios of (mean of X's runs - mean
  of Y's), with a stratified-bootstrap 95 % CI over runs, each training's scenario scores resampled
  together (:func:`~softarm.stats.run_mean_difference`),
  and rliable's probability of improvement over runs averaged over the scenarios, success rates
  within 1 pp counting as ties (:func:`~softarm.stats.run_probability_of_improvement`): effect
  sizes, not tests; with :data:`~softarm.significance.FEW_RUNS` or fewer runs a side that interval
  is unreliable, and the row gives the n's own permutation p and its smallest attainable value;
- one test pooling n: a permutation test of the training labels stratified by n, each training's
  scenario scores kept together (:func:`~softarm.significance.stratified_permutation_test`),
  statistic the mean over n and scenarios of the difference of means; then Holm's correction over
  every (comparison, metric) test of the family that was run (:func:`~softarm.significance.holm`).

Why pooled: with 5 against 5 trainings at one n, no relabelling test can go below p = 2/252
(the observed split and its mirror), so a per-n test could never survive a correction over the
family; within n the labels are exchangeable under the null, and the strata give 252^3 labellings.

The table, its CSV and the figure are written by :mod:`softarm.report.observability_render`
(:func:`~softarm.report.observability_render.write_observability`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import polars as pl

from softarm.config import ARCHS
from softarm.lake.summary import scores
from softarm.metrics import FINAL_DISTANCE, SUCCESS_RATE, Metric
from softarm.significance import (
    FEW_RUNS,
    holm,
    smallest_permutation_p,
    stratified_mean_difference,
    stratified_permutation_test,
)
from softarm.stats import run_mean_difference, run_probability_of_improvement

SETTINGS = {
    "full": "full observation, mean-field messages (the ablation's runs)",
    "k0": "local observation, k = 0, mean-field messages",
    "k1": "local observation, k = 1, mean-field messages",
    "k0_neighbours": "local observation, k = 0, chain messages (1 round)",
    "k1_neighbours": "local observation, k = 1, chain messages (1 round)",
}
"""The labels a setting's lake may be given, and what each is."""
RECORDED = {
    "full": ("full", "mean_field"),
    "k0": ("local k=0", "mean_field"),
    "k1": ("local k=1", "mean_field"),
    "k0_neighbours": ("local k=0", "neighbours"),
    "k1_neighbours": ("local k=1", "neighbours"),
}
"""What the trainings of each setting record in their provenance (``observation``, ``messages``;
:func:`softarm.rl.provenance.training_provenance`)."""


def check_setting(label: str, provenance: pl.DataFrame) -> None:
    """ValueError unless every training of ``provenance`` (:func:`softarm.report.confounds.read_provenance`
    of the lake labelled ``label``) that recorded its observation and messages recorded ``label``'s:
    swapped labels would compare the settings the wrong way round. PPO sees the state in every
    setting, and only MAPPO sends messages, so only what shapes each learner is checked."""
    from softarm.config.names import base_arch
    from softarm.rl.provenance import UNKNOWN

    expected = dict(zip(("observation", "messages"), RECORDED[label]))
    for row in provenance.iter_rows(named=True):
        base = base_arch(row["arch"])
        keys = [] if base == "ppo" else ["observation", "messages"] if base == "mappo" else ["observation"]
        for key in keys:
            if row[key] not in (None, UNKNOWN, expected[key]):
                raise ValueError(
                    f"--setting {label}: {row['arch']} n={row['n']} seed={row['seed']} was trained with "
                    f"{key} {row[key]}, not {label}'s {expected[key]} (its recorded provenance)"
                )


METRICS = (SUCCESS_RATE, FINAL_DISTANCE)
"""The metrics compared, each in its unit (pp, mm)."""
ALPHA = 0.05
"""The family-wise error rate of the verdicts (Holm-adjusted p at most this)."""
UNRESOLVED = "no difference shown"
"""The verdict of a test whose Holm-adjusted p exceeds :data:`ALPHA`."""
PERMUTATIONS = 20_000
"""Monte Carlo relabellings of each test, by default."""


@dataclass(frozen=True)
class Side:
    setting: str
    arch: str

    def __str__(self) -> str:
        return f"{self.arch} ({self.setting})"


@dataclass(frozen=True)
class Comparison:
    x: Side
    y: Side
    question: str
    """What it answers: messages, topology, cost of local observation, vs centralised."""

    @property
    def name(self) -> str:
        return f"{self.x} vs {self.y}"


def _family() -> tuple[Comparison, ...]:
    comparisons = []
    for k in ("k0", "k1"):
        chain = f"{k}_neighbours"
        comparisons += [
            Comparison(Side(k, "mappo"), Side(k, "mappo_nomsg"), "messages"),
            Comparison(Side(k, "mappo"), Side(k, "ippo"), "messages"),
            Comparison(Side(chain, "mappo"), Side(k, "mappo"), "topology"),
            Comparison(Side(k, "mappo"), Side("full", "mappo"), "cost of local observation"),
            Comparison(Side(chain, "mappo"), Side("full", "mappo"), "cost of local observation"),
            Comparison(Side(k, "mappo"), Side("full", "ppo"), "vs centralised"),
            Comparison(Side(chain, "mappo"), Side("full", "ppo"), "vs centralised"),
        ]
    # The controls of "vs centralised": per-section learners that see everything, against PPO. A
    # local learner's lead over PPO is about observation only as far as it exceeds theirs.
    comparisons += [
        Comparison(Side("full", "mappo"), Side("full", "ppo"), "control: per-section vs centralised"),
        Comparison(Side("full", "ippo"), Side("full", "ppo"), "control: per-section vs centralised"),
    ]
    return tuple(comparisons)


FAMILY = _family()
"""Every comparison of the study, in the order of the table; Holm corrects over all of them."""


def setting_archs(label: str) -> list[str]:
    """The archs of setting ``label`` that :data:`FAMILY` reads (what its lake must hold)."""
    if label not in SETTINGS:
        raise ValueError(f"unknown setting {label!r} (known: {', '.join(SETTINGS)})")
    used = {side.arch for c in FAMILY for side in (c.x, c.y) if side.setting == label}
    return [arch for arch in ARCHS if arch in used]


def run_scores(episodes: dict[str, pl.DataFrame]) -> pl.DataFrame:
    """One row per run (setting, scenario, arch, n, seed) of the learners of each setting's final
    episodes: :func:`softarm.lake.summary.scores`."""
    frames = [
        scores(frame.filter(pl.col("arch").is_in(ARCHS)), by=("scenario", "arch", "n", "seed")).with_columns(
            setting=pl.lit(label)
        )
        for label, frame in episodes.items()
    ]
    return pl.concat(frames, how="diagonal_relaxed") if frames else pl.DataFrame()


def _matrix(runs: pl.DataFrame, side: Side, n: int, metric: Metric, scenarios: list[str]) -> np.ndarray:
    """[runs, scenarios] of ``metric`` in the lake's unit for ``side`` at ``n``; a ValueError names a
    training without a score in every scenario (its scenarios must stay together)."""
    part = runs.filter((pl.col("setting") == side.setting) & (pl.col("arch") == side.arch) & (pl.col("n") == n))
    wide = part.pivot(on="scenario", index="seed", values=metric.name).sort("seed")
    missing = [s for s in scenarios if s not in wide.columns]
    incomplete = wide.filter(pl.any_horizontal(pl.col(s).is_null() for s in scenarios if s in wide.columns))
    if missing or not incomplete.is_empty():
        seeds = incomplete["seed"].to_list() if not missing else wide["seed"].to_list()
        raise ValueError(f"{side} n={n}: seeds {seeds} lack a score in some of the scenarios {scenarios}")
    return wide.select(scenarios).to_numpy().astype(float)


def _present(runs: pl.DataFrame) -> dict[Side, set[int]]:
    return {
        Side(setting, arch): set(part["n"].to_list()) for (setting, arch), part in runs.group_by(["setting", "arch"])
    }


def observability(
    runs: pl.DataFrame,
    n_boot: int = 1000,
    permutations: int = PERMUTATIONS,
    seed: int = 0,
    family: Sequence[Comparison] = FAMILY,
) -> tuple[list[dict], list[dict]]:
    """(rows, not run). ``rows``: per comparison of ``family`` that the runs allow and metric, one
    row per n with the difference and P(X better), then the pooled test's row (``n`` "pooled")
    with its p, the smallest p its strata's sizes allow (``p_floor``), the Holm-adjusted p over
    every pooled row and its verdict. ``not run``: the
    comparisons skipped, with why. Differences are X - Y in the metric's unit."""
    present = _present(runs)
    scenarios = sorted(set(runs["scenario"].to_list())) if not runs.is_empty() else []
    rows, skipped, tests = [], [], []
    for comparison in family:
        absent = [str(side) for side in (comparison.x, comparison.y) if side not in present]
        ns = sorted(present[comparison.x] & present[comparison.y]) if not absent else []
        if absent or not ns:
            why = f"no runs of {', '.join(absent)}" if absent else "no n with runs of both"
            skipped.append({"comparison": comparison.name, "question": comparison.question, "reason": why})
            continue
        for metric in METRICS:
            strata = [
                (_matrix(runs, comparison.x, n, metric, scenarios), _matrix(runs, comparison.y, n, metric, scenarios))
                for n in ns
            ]
            base = {"comparison": comparison.name, "question": comparison.question, "metric": metric.name}
            base |= {"x": str(comparison.x), "y": str(comparison.y), "unit": metric.unit}
            per_n = []
            whole = [0] * len(scenarios)  # a training's scenario scores are resampled together
            for n, (x, y) in zip(ns, strata):
                diff, low, high = run_mean_difference(
                    metric.scale * x, metric.scale * y, n_boot, seed=seed, groups=whole
                )
                p_better, p_low, p_high = run_probability_of_improvement(
                    metric.sign * x, metric.sign * y, tie=metric.tie, n_boot=n_boot, seed=seed, groups=whole
                )
                spread = x.shape[0] > 1 and y.shape[0] > 1
                few = spread and min(x.shape[0], y.shape[0]) <= FEW_RUNS
                per_n.append(p_better)
                rows.append(
                    base
                    | {
                        "n": str(n),
                        "runs_x": x.shape[0],
                        "runs_y": y.shape[0],
                        "difference": diff,
                        "difference_low": low,
                        "difference_high": high,
                        "p_x_better": p_better,
                        "p_x_better_low": p_low if spread else None,
                        "p_x_better_high": p_high if spread else None,
                    }
                    | (few_runs_test(x, y, permutations, seed) if few else {})
                )
            xs, ys = [metric.scale * x for x, _ in strata], [metric.scale * y for _, y in strata]
            diff, low, high = stratified_mean_difference(xs, ys, n_boot, seed=seed)
            _, p, labellings, exact = stratified_permutation_test(xs, ys, permutations, seed=seed)
            pooled = base | {
                "n": "pooled",
                "runs_x": sum(x.shape[0] for x in xs),
                "runs_y": sum(y.shape[0] for y in ys),
                "difference": diff,
                "difference_low": low,
                "difference_high": high,
                "p_x_better": float(np.mean(per_n)),
                "p_x_better_low": None,
                "p_x_better_high": None,
                "p": p,
                "p_floor": smallest_permutation_p([(x.shape[0], y.shape[0]) for x, y in strata], permutations),
                "labellings": labellings,
                "exact": exact,
                "pooled_n": " ".join(map(str, ns)),
            }
            rows.append(pooled)
            tests.append(pooled)
    for row, adjusted in zip(tests, holm([t["p"] for t in tests])):
        row["p_holm"] = adjusted
        row["verdict"] = _verdict(row, adjusted)
    return rows, skipped


def few_runs_test(x: np.ndarray, y: np.ndarray, permutations: int, seed: int) -> dict:
    """A per-n row's ``p`` and ``p_floor`` beside its interval over :data:`FEW_RUNS` or fewer runs a
    side: the permutation test of that n's training labels and the smallest p it can give; read
    with the interval, outside Holm's family (which holds the pooled tests only)."""
    _, p, _, _ = stratified_permutation_test([x], [y], permutations, seed=seed)
    return {"p": p, "p_floor": smallest_permutation_p([(x.shape[0], y.shape[0])], permutations)}


def _verdict(row: dict, adjusted: float) -> str:
    """X better or worse where the Holm-adjusted p is at most :data:`ALPHA`, else :data:`UNRESOLVED`."""
    if adjusted > ALPHA:
        return UNRESOLVED
    return "X better" if (row["difference"] > 0) == metric_of(row).higher_is_better else "X worse"


def metric_of(row: dict) -> Metric:
    """The metric of :data:`METRICS` that a row of :func:`observability` compares."""
    return next(m for m in METRICS if m.name == row["metric"])
