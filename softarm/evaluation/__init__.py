"""Batched, reproducible evaluation of a controller over many episodes (the paper's III.C-D).

- :mod:`~softarm.streams`: the per-episode action noise streams;
- :mod:`~softarm.evaluation.policies`: the one controller interface, the baselines, :func:`make_policy`;
- :mod:`~softarm.evaluation.trained`: a checkpoint's actor as a controller;
- :mod:`~softarm.evaluation.runner`: the episode runner and its per-episode metrics.

Its rows go to the lake through :mod:`softarm.lake.evaluation`, its summaries to MLflow through
:func:`softarm.tracking.log_cell_summary`.
"""
