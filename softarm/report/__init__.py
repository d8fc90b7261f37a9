"""Aggregation of the results lake into the paper's tables and figures, and beyond them.

- :mod:`softarm.report.data`: reading the hive-partitioned lake;
- :mod:`softarm.report.tables`: Tables I and II, MAPPO-vs-PPO, training cost;
- :mod:`softarm.report.figures`: training curves, metric vs n, snapshots, settling time, ...
"""
