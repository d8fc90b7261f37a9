"""The report: the lake aggregated into the paper's tables and figures, and beyond them.

Organised by analysis: each module below computes one analysis and writes its table(s) and its
figure, so what a table prints and what its figure draws come from one computation and change
together. What they share is stated once, in small modules of its own.

Analyses (each a ``softarm report`` subcommand of the same name):

- :mod:`~softarm.report.scenario_tables`: Tables I and II (with the mean-action seeds), the metric
  vs n figure and the comparison with the paper's Table I, all drawn from the same cells;
- :mod:`~softarm.report.seeds`: each training seed's success, table and strip plot;
- :mod:`~softarm.report.improvement`: P(X beats Y) per (scenario, n) on episodes, the difference
  in units and the crossover n;
- :mod:`~softarm.report.aggregate`: rliable over runs: IQM, mean, P(X > Y), performance profiles;
  its tables' Markdown rendered by :mod:`~softarm.report.aggregate_render`;
- :mod:`~softarm.report.sample_efficiency`: checkpoint success vs env steps, steps to a level;
- :mod:`~softarm.report.training`: training curves and training cost;
- :mod:`~softarm.report.physical`: rod snapshots and the settling time after the impulse;
- :mod:`~softarm.report.compare`: two lakes that differ in one factor, per cell;
- :mod:`~softarm.report.exploration`: the policies' log-std per action dimension;
- :mod:`~softarm.report.workspace`: the task family (sampled targets): a summary per cell over
  trainings; its binned views in :mod:`~softarm.report.workspace_maps`, success over (theta, phi)
  bins and against the target's distance from the rest tip, each with its figure;
- :mod:`~softarm.report.observability`: the local-observability study over several lakes, a declared
  family of X vs Y comparisons over training runs with Holm-corrected permutation tests; its table,
  CSV and figure rendered by :mod:`~softarm.report.observability_render`.

Shared:

- :mod:`softarm.metrics` (beside the lake, which summarises by it): each metric's name, column,
  unit, direction, label, digits and tie; :mod:`softarm.lake.summary`: the run scores and the
  per-cell summary every analysis reads its numbers from;
- :mod:`~softarm.report.labels`: each learner's, baseline's and scenario's labels and colour;
- :mod:`~softarm.report.data`: reading the lake; :mod:`~softarm.report.render`: CSV, Markdown and
  the paper's LaTeX; :mod:`~softarm.report.plotting`: saving a PNG, error bars, bands over seeds
  and the scripted reference line.
"""

import matplotlib

matplotlib.use("Agg")  # every figure is a PNG written by a job without a display
