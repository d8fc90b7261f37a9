"""``softarm bench env`` runs and reports every row; its speed goals live in README, not here."""

import argparse

from softarm.bench.env import BATCH_SIZES, run


def test_bench_env_reports_all_rows_and_ratios():
    result = run(argparse.Namespace(n=2, seconds=0.05, repeats=1))
    kinds = [(row["kind"], row["B"]) for row in result["table"]]
    assert kinds == [("naive", 64)] + [("batched", b) for b in BATCH_SIZES] + [("floor", 64)]
    assert all(row["arm_steps_per_s"] > 0 for row in result["table"])
    assert result["ratio_vs_naive"] > 0 and result["floor_over_batched"] > 0
