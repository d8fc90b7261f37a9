import argparse

import pytest

import softarm.bench.workflow as bench
from softarm.configfile import load_config
from tests.rl.rl_helpers import ROOT


def test_schedule_runs_the_longest_ready_job_first_and_waits_for_trainings():
    jobs = [
        bench.Job("train/a", 10.0),
        bench.Job("train/b", 4.0),
        bench.Job("eval/a", 3.0, after="train/a"),
        bench.Job("eval/b1", 2.0, after="train/b"),
        bench.Job("eval/b2", 2.0, after="train/b"),
    ]
    # Core 1: train/a (0-10), eval/a (10-13). Core 2: train/b (0-4), eval/b1 (4-6), eval/b2 (6-8).
    assert bench.schedule(jobs, cores=2) == 13.0
    assert bench.schedule(jobs, cores=1) == 21.0
    with pytest.raises(ValueError, match="does not exist"):
        bench.schedule([bench.Job("eval", 1.0, after="nowhere")], cores=2)


def test_the_paper_workflow_has_every_job_of_the_grid():
    train_s = {(a, n): 1.0 for a in ("ppo", "mappo") for n in (2, 3, 4, 6, 8, 12)}
    eval_s = {k: {2: 1e-5, 12: 2e-5} for k in ("ppo", "mappo", "random")}
    jobs = bench.workflow_jobs(
        train_s, eval_s, {2: (1e-5, 100.0), 12: (1e-5, 120.0)}, 2.0, load_config(ROOT / "config.yaml"), 1000
    )
    kinds = [j.name.split("/")[0] for j in jobs]
    assert {k: kinds.count(k) for k in set(kinds)} == {
        "train": 12,
        "ingest": 12,
        "curve": 12,
        "evaluate": 36,
        "baseline": 36,
        "aggregate": bench.AGGREGATE_JOBS,
    }
    train = {j.name: j.seconds for j in jobs}
    assert train["train/ppo/n2"] == 2.0 + 10_000 * 1.0
    # 10,000 episodes of 1000 steps at 1e-5 s per arm-step, plus the start-up.
    assert train["evaluate/ppo/n2/nominal"] == pytest.approx(2.0 + 10_000 * 1000 * 1e-5)
    # The baselines' lean episode count (config.yaml: budgets.paper.evaluate.baseline_episodes).
    assert train["baseline/random/n2/nominal"] == pytest.approx(2.0 + 1000 * 1000 * 1e-5)

    # Side by side, each training's compute grows by its arch's slowdown, every evaluation's by
    # their mean; the start-up does not.
    slow = bench.workflow_jobs(
        train_s,
        eval_s,
        {2: (1e-5, 100.0), 12: (1e-5, 120.0)},
        2.0,
        load_config(ROOT / "config.yaml"),
        1000,
        {"ppo": 1.5, "mappo": 2.5},
    )
    seconds = {j.name: j.seconds for j in slow}
    assert seconds["train/ppo/n2"] == 2.0 + 1.5 * 10_000 and seconds["train/mappo/n2"] == 2.0 + 2.5 * 10_000
    assert seconds["evaluate/ppo/n2/nominal"] == pytest.approx(2.0 + 2.0 * 10_000 * 1000 * 1e-5)
    assert seconds["baseline/random/n2/nominal"] == pytest.approx(2.0 + 2.0 * 1000 * 1000 * 1e-5)


@pytest.mark.slow
def test_bench_workflow_measures_and_projects():
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    result = bench.run(
        parser.parse_args(["--n", "2", "--updates", "1", "--cores", "2", "--config", str(ROOT / "config.yaml")])
    )
    assert result["projected_paper_hours"] > 0 and result["projected_paper_hours_fp32"] > 0
    assert result["speedup_vs_fp32"] == pytest.approx(
        result["projected_paper_hours_fp32"] / result["projected_paper_hours"], rel=0.05
    )
    assert {r["jobs"] for r in result["table"]} == {"train", "evaluate", "curve", "baseline", "ingest", "aggregate"}
    assert all(v[2] > 0 for v in result["eval_us_per_arm_step"].values())
    assert result["learned_episode_steps"] == 1000 and result["startup_s"] > 0
    # Two trainings at once, one per core, against one alone: a measured ratio per arch.
    assert [(r["arch"], r["n"], r["processes"]) for r in result["side_by_side"]] == [("ppo", 2, 2), ("mappo", 2, 2)]
    for row in result["side_by_side"]:
        assert row["slowdown"] == pytest.approx(row["s_per_update_side_by_side"] / row["s_per_update_alone"], rel=0.01)
    assert result["projected_paper_hours_alone"] > 0
