"""The aggregate tables' Markdown (:mod:`softarm.report.aggregate` computes their rows): IQM and
mean per (scenario, metric, arch), then P(X > Y) with the difference of means, each with its
caption."""

from __future__ import annotations

import functools

from softarm.metrics import METRICS, Metric
from softarm.report.labels import REFERENCE
from softarm.report.render import interval, markdown_table
from softarm.significance import FEW_RUNS

ONE_RUN_P = "With one training per cell, P is the share of n at which that training of X beat Y's. "
FEW_RUNS_NOTE = (
    f" With {FEW_RUNS} or fewer runs on a trained side the difference's bootstrap interval is "
    "*unreliable* (it resamples a handful of values and comes out too narrow); between two learners "
    "the row gives beside its runs the two-sided permutation p of the training labels within each n (every "
    "relabelling where they number at most 20,000, else 20,000 drawn) and the smallest p their run "
    f"counts allow (0.100 for 3 against 3 at one n); {REFERENCE}, one exact run, allows no such test."
)


EVALUATION_NOTE = (
    " Evaluation: how the runs compared were scored. *sampled*: every action drawn from the policy; "
    f"*mean action*: the learners' deterministic mean action, the mode {REFERENCE} acts in; *sampled "
    f"against mean action*: the learners sampled against the deterministic {REFERENCE}, a comparison that "
    "mixes the controller with the evaluation mode."
)


def _in_unit(metric: Metric, value: float) -> str:
    """A run score in the lake's unit, printed in the metric's."""
    return f"{metric.scale * value:.{metric.unit_decimals}f}"


def aggregate_markdown(rows: list[dict], pairs: list[dict]) -> str:
    """Both tables: IQM and mean per (scenario, metric, arch), then P(X > Y) with the difference."""
    one_run = all(r["runs"] == 1 for r in rows if r["arch"] != REFERENCE)
    spread = (
        "**One training per cell: no interval is printed.** A bootstrap over one run per n has no "
        "spread between trainings to show; each value describes that training only."
        if one_run
        else "[95 % stratified-bootstrap CI] over training runs (seeds resampled within each n)."
    )
    body = []
    for r in rows:
        metric = METRICS[r["metric"]]
        f = functools.partial(_in_unit, metric)
        exact = r["runs"] == 1
        iqm = f(r["iqm"]) + ("" if exact else interval(r["iqm_low"], r["iqm_high"], f))
        mean = f(r["mean"]) + ("" if exact else interval(r["mean_low"], r["mean_high"], f))
        body.append([r["scenario"], metric.heading, r["arch"], iqm, mean, f"{r['runs']} x {r['tasks']}"])
    lines = markdown_table(
        "**Aggregates over runs (rliable).** A run is one training seed at one n, scored by the mean "
        "over its evaluation episodes; IQM (interquartile mean: the mean of the middle half of the run "
        "scores, rliable's trimmed mean) and mean over runs x n. "
        f"{REFERENCE} is the reference controller (no training: one exact run per n). {spread}",
        ["scenario", "metric", "arch", "IQM", "mean", "runs x n"],
        body,
    )
    body = []
    for r in pairs:
        metric = METRICS[r["metric"]]
        p = f"{r['p_x_better']:.2f}" + interval(r["ci_low"], r["ci_high"], lambda v: f"{v:.2f}")
        d = functools.partial(_difference, metric)
        diff = d(r["difference"]) + interval(r["difference_low"], r["difference_high"], d) + f" {metric.unit}"
        runs = f"{r['runs_x']}, {r['runs_y']}"
        if r.get("few_runs"):  # beside the interval, what so few runs allow
            test = "" if r["p"] is None else f"; p {r['p']:.3f}, smallest {r['p_floor']:.3f}"
            runs += f" (interval unreliable{test})"
        body.append([r["scenario"], metric.heading, r["x"], r["y"], p, diff, runs, r.get("evaluation", "sampled")])
    lines.append("")
    lines += markdown_table(
        "**Probability of improvement over runs (rliable), with the difference of means.** P(X > Y): "
        "the chance that a run of X beats a run of Y at the same n (higher success; lower final distance "
        "or episode length; a tie, or success rates within 1 percentage point, counts 1/2), averaged "
        "over n. Difference: mean over n of (mean of X's "
        "runs - mean of Y's runs), in percentage points, mm or steps (negative distance or length: X "
        f"lower). {ONE_RUN_P if one_run else ''}"
        "[95 % stratified-bootstrap CIs over runs where each trained side has several.]"
        f"{FEW_RUNS_NOTE if any(r.get('few_runs') for r in pairs) else ''}{EVALUATION_NOTE}",
        ["scenario", "metric", "X", "Y", "P(X > Y)", "difference X - Y", "runs X, Y", "evaluation"],
        body,
    )
    return "\n".join(lines) + "\n"


def _difference(metric: Metric, value: float) -> str:
    """A difference already in the metric's unit, signed."""
    return f"{value:+.{metric.unit_decimals}f}"
