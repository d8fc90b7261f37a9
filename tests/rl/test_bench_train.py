import argparse

import softarm.bench.train as bench


def test_bench_train_reports_rates_and_projection():
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    result = bench.run(parser.parse_args(["--n", "2", "3", "--updates", "1", "--cores", "2"]))
    rows = result["table"]
    assert [(r["arch"], r["n"]) for r in rows] == [("ppo", 2), ("ppo", 3), ("mappo", 2), ("mappo", 3)]
    assert all(r["env_steps_per_s"] > 0 and r["samples_per_s"] > 0 and r["s_per_update"] > 0 for r in rows)
    per_training = result["projected_hours_per_training"]
    assert len(per_training) == 12
    # n beyond the measured range is extrapolated flat (np.interp), so n=12 equals the n=3 measurement.
    assert per_training["mappo-n12"] == per_training["mappo-n3"]
    total = sum(per_training.values()) / 2  # of values rounded to 0.01 h each
    assert abs(result["projected_paper_hours"] - total) <= 12 * 0.005 / 2 + 1e-9
