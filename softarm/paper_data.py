"""The published numbers of arXiv 2511.02192, Tables I and II, as data.

``softarm/data/paper_tables.csv`` is transcribed digit for digit from the paper's LaTeX
source: one row per (scenario, metric, policy, n) with the printed mean and, where the paper
prints ``mean ± sd``, the sd (empty otherwise). Success rates are in percent, as printed.
The paper's Scenario 2 centralised success at n = 2 reads 43.36 (the text says 73 %, and
43.36 is the scenario 3 action magnitude); it is kept as printed. Its metrics are
:data:`softarm.metrics.PAPER_METRICS`, its policies the ``paper`` names of
:data:`softarm.report.labels.POLICIES`.
"""

from __future__ import annotations

import csv
from importlib import resources

PAPER_N = (2, 3, 4, 6, 8, 12)


def paper_tables() -> list[dict]:
    """Rows of the published tables: table, scenario, metric, policy, n, mean, sd (None if not printed)."""
    text = resources.files("softarm").joinpath("data/paper_tables.csv").read_text()
    rows = []
    for row in csv.DictReader(text.splitlines()):
        rows.append(
            {
                "table": row["table"],
                "scenario": row["scenario"],
                "metric": row["metric"],
                "policy": row["policy"],
                "n": int(row["n"]),
                "mean": float(row["mean"]),
                "sd": float(row["sd"]) if row["sd"] else None,
            }
        )
    return rows
