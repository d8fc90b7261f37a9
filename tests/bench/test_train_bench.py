import argparse

import pytest

import softarm.bench.train as bench
from softarm.rl import precision


def test_bench_train_compares_the_fp32_path_with_bf16_and_projects():
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    result = bench.run(parser.parse_args(["--n", "2", "3", "--updates", "1", "--cores", "2", "--precision", "bf16"]))
    rows = result["table"]
    assert [(r["arch"], r["n"]) for r in rows] == [("ppo", 2), ("ppo", 3), ("mappo", 2), ("mappo", 3)]
    for r in rows:
        assert r["env_steps_per_s"] > 0 and r["samples_per_s_fp32"] > 0 and r["samples_per_s_bf16"] > 0
        assert abs(r["speedup"] - r["samples_per_s_bf16"] / r["samples_per_s_fp32"]) < 0.01
    assert result["precision"] == "bf16"
    per_training = result["projected_hours_per_training"]
    assert len(per_training) == 12
    # n beyond the measured range is extrapolated flat (np.interp), so n=12 equals the n=3 measurement.
    assert per_training["mappo-n12"] == per_training["mappo-n3"]
    total = sum(per_training.values()) / 2  # of values rounded to 0.01 h each
    assert abs(result["projected_paper_hours"] - total) <= 12 * 0.005 / 2 + 1e-9
    ratio = result["projected_paper_hours_fp32"] / result["projected_paper_hours"]
    assert abs(result["speedup_vs_fp32"] - ratio) < 0.05 + 0.01 * ratio


@pytest.mark.parametrize(("native", "paths"), [(False, {"fp32"}), (True, {"fp32", "bf16"})])
def test_bench_train_by_default_measures_the_precisions_that_make_sense_on_this_cpu(monkeypatch, native, paths):
    monkeypatch.setattr(precision, "native_bf16", lambda: native)
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    result = bench.run(parser.parse_args(["--n", "2", "--updates", "1", "--cores", "1"]))
    assert result["precision_requested"] == "auto" and result["precision"] == ("bf16" if native else "fp32")
    assert result["cpu_capability"].endswith("native bf16") and ("no native" in result["cpu_capability"]) != native
    measured = {key.removeprefix("s_per_update_") for key in result["table"][0] if key.startswith("s_per_update_")}
    assert measured == paths


def test_bench_train_compile_times_eager_against_compiled_forwards(monkeypatch):
    monkeypatch.setattr(precision, "native_bf16", lambda: False)  # fp32 alone, whatever the CPU
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    # PPO alone: its cold compile is the shorter (MAPPO's graphs take about twice as long).
    result = bench.run(parser.parse_args(["--compile", "--archs", "ppo", "--n", "2", "--updates", "1"]))
    assert result["precisions"] == ["fp32"] and result["cpu_capability"].endswith("no native bf16")
    [row] = result["table"]
    assert (row["arch"], row["n"], row["precision"]) == ("ppo", 2, "fp32")
    for what, eager, compiled in [
        ("update_speedup", "s_per_update_eager", "s_per_update_compiled"),
        ("actor_speedup", "s_actor_per_rollout_eager", "s_actor_per_rollout_compiled"),
    ]:
        assert row[eager] > 0 and row[compiled] > 0
        ratio = row[eager] / row[compiled]  # of times rounded to 0.1 ms
        assert abs(row[what] - ratio) <= 0.005 + 0.01 * ratio
    assert row["compile_warmup_s"] > 0 and row["graphs_compiled_while_timed"] == 0
    # Same weights, same state: the compiled forwards give the eager means and values.
    assert row["mean_max_abs_diff"] < 1e-5 and row["value_max_abs_diff"] < 1e-5


def test_bench_train_archs_apply_to_compile_only():
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    with pytest.raises(ValueError, match="--archs applies to --compile only"):
        bench.run(parser.parse_args(["--archs", "ppo", "--n", "2", "--updates", "1"]))


def test_bench_profile_lists_the_update_operators_by_cost():
    import softarm.bench.profile as profile

    parser = argparse.ArgumentParser()
    profile.add_arguments(parser)
    result = profile.run(parser.parse_args(["--arch", "mappo", "--n", "2", "--top", "5"]))
    rows = result["table"]
    assert len(rows) == 5 and result["samples"] == 2016
    assert [r["self_ms"] for r in rows] == sorted((r["self_ms"] for r in rows), reverse=True)
    assert any("mm" in r["op"] for r in rows)  # the matmuls are among the top costs
