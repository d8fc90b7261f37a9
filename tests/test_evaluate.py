"""The evaluator: per-episode noise streams, shard independence, metrics, CLI, bad input, MLflow."""

import json
from pathlib import Path

import numpy as np
import polars as pl
import pyarrow as pa
import pytest
import yaml

from softarm import cli
from softarm.config import DisturbanceParams, EnvConfig, TaskParams
from softarm.envs.core import StepResult
from softarm.evaluate import (
    CheckpointPolicy,
    DeterministicBaseline,
    EpisodeAccumulator,
    RandomBaseline,
    counter_normal,
    counter_uniform,
    episode_keys,
    run_episodes,
)
from softarm.lake.query import lake_summary, sql, summarize, wilson_interval
from softarm.policies import ScriptedPolicy

SHORT = EnvConfig(task=TaskParams(horizon=40), disturbance=DisturbanceParams(step=5))


def softarm(*argv: str) -> int:
    """The ``softarm`` CLI, in process."""
    return cli.main(list(argv))


@pytest.fixture(autouse=True)
def _no_stray_mlflow(tmp_path, monkeypatch):
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    monkeypatch.setenv("SOFTARM_NO_MLFLOW", "1")


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory):
    """A smoke MAPPO run (n=3, seed 1) with its checkpoints and its MLflow parent run."""
    import os

    from softarm.rl.train import resolve_spec, train

    out = tmp_path_factory.mktemp("run")
    saved = os.environ.get("MLFLOW_TRACKING_URI")
    os.environ["MLFLOW_TRACKING_URI"] = f"sqlite:///{out / 'mlflow.db'}"
    try:
        train(resolve_spec("mappo", 3, 1, "smoke"), out / "mappo", progress=False)
    finally:
        if saved is None:
            os.environ.pop("MLFLOW_TRACKING_URI")
        else:
            os.environ["MLFLOW_TRACKING_URI"] = saved
    return out / "mappo"


def test_noise_streams_are_uniform_independent_and_keyed_by_episode():
    keys = episode_keys(3, np.arange(2000))
    u = counter_uniform(keys, np.zeros(2000, dtype=np.int64), 50)
    assert ((u > 0) & (u < 1)).all()
    assert abs(u.mean() - 0.5) < 0.005 and abs(u.var() - 1 / 12) < 0.002
    assert abs(np.corrcoef(u[:, 0], u[:, 1])[0, 1]) < 0.05
    z = counter_normal(keys, np.full(2000, 7), 50)
    assert abs(z.mean()) < 0.02 and abs(z.std() - 1) < 0.02
    # A row's stream depends on (seed, episode, step) only.
    again = counter_uniform(episode_keys(3, np.array([1999, 5])), np.array([0, 0]), 50)
    np.testing.assert_array_equal(again, u[[1999, 5]])
    assert not np.array_equal(counter_uniform(keys[:1], np.array([1]), 50), u[:1])
    assert not np.array_equal(counter_uniform(episode_keys(4, np.array([0])), np.array([0]), 50), u[:1])


def _step(reward, distance, norm, step, success=False, truncated=False):
    one = lambda v, dtype=float: np.array([v], dtype=dtype)  # noqa: E731
    return StepResult(
        state=np.zeros((1, 9)), final_state=np.zeros((1, 9)), reward=one(reward), agent_rewards=np.zeros((1, 1)),
        terminated=one(success, bool), truncated=one(truncated, bool), success=one(success, bool),
        unstable=one(False, bool), tip_distance=one(distance), episode_step=one(step, np.int64),
        action_norm=one(norm),
    )


def test_metrics_of_a_hand_made_episode():
    acc = EpisodeAccumulator(1, onset_step=1)
    acc.start(np.array([0]))
    steps = [_step(1.0, 0.5, 2.0, 1), _step(2.0, 0.2, 4.0, 2), _step(3.0, 0.025, 6.0, 3, success=True)]
    for s in steps:
        acc.observe(s, np.array([True]))
    m = acc.finish(steps[-1], np.array([0]))
    assert m["success"].tolist() == [True] and m["truncated"].tolist() == [False]
    assert m["episode_length"].tolist() == [3]
    assert m["final_distance"].tolist() == [0.025] and m["min_distance"].tolist() == [0.025]
    assert m["mean_action_magnitude"].tolist() == [4.0]
    assert m["return"].tolist() == [6.0]
    # Impulse during step index 1 (the 2nd step): steps 2 and 3 count, so settling time 2.
    assert m["settling_time"].tolist() == [2]

    # A failure keeps its minimum distance; an inactive slot does not accumulate.
    acc = EpisodeAccumulator(1, onset_step=1)
    acc.start(np.array([0]))
    acc.observe(_step(1.0, 0.3, 5.0, 1), np.array([True]))
    acc.observe(_step(9.0, 0.0, 99.0, 1), np.array([False]))
    end = _step(-0.5, 0.4, 1.0, 2, truncated=True)
    acc.observe(end, np.array([True]))
    m = acc.finish(end, np.array([0]))
    assert m["min_distance"].tolist() == [0.3] and m["final_distance"].tolist() == [0.4]
    assert m["return"].tolist() == [0.5] and m["mean_action_magnitude"].tolist() == [3.0]
    assert m["settling_time"].tolist() == [-1]  # null in the lake

    # Success before the onset: no settling time.
    acc = EpisodeAccumulator(1, onset_step=5)
    acc.start(np.array([0]))
    end = _step(1.0, 0.01, 1.0, 1, success=True)
    acc.observe(end, np.array([True]))
    assert acc.finish(end, np.array([0]))["settling_time"].tolist() == [-1]


def _shards(policy, n, scenario, config, seed, cuts, batch_sizes, step_episodes=3):
    parts = [
        run_episodes(policy, n, scenario, b - a, seed, episode_start=a, config=config, batch_size=bs,
                     step_episodes=step_episodes)
        for (a, b), bs in zip(zip(cuts[:-1], cuts[1:]), batch_sizes)
    ]
    return pa.concat_tables([p.episodes for p in parts]), pa.concat_tables([p.steps for p in parts])


def test_random_policy_rows_do_not_depend_on_batch_size_or_sharding():
    one = run_episodes(RandomBaseline(SHORT), 2, "disturbance", 12, 7, config=SHORT, batch_size=12, step_episodes=3)
    episodes, steps = _shards(RandomBaseline(SHORT), 2, "disturbance", SHORT, 7, [0, 2, 5, 9, 12], [1, 2, 3, 5])
    assert one.episodes.equals(episodes)
    assert one.steps.equals(steps)
    assert one.episodes.column("episode").to_pylist() == list(range(12))
    assert len(set(one.episodes.column("final_distance").to_pylist())) == 12  # episodes really differ
    other_seed = run_episodes(RandomBaseline(SHORT), 2, "disturbance", 12, 8, config=SHORT, batch_size=12)
    assert other_seed.episodes.column("return").to_pylist() != one.episodes.column("return").to_pylist()


@pytest.mark.parametrize("deterministic", [False, True])
def test_checkpoint_rows_do_not_depend_on_batch_size_or_sharding(trained_run, deterministic):
    from softarm.rl.checkpoint import load_policy
    from softarm.rl.rundir import RunDir

    (_, path), *_ = RunDir(trained_run).checkpoints()
    policy = CheckpointPolicy(load_policy(path), deterministic)
    one = run_episodes(policy, 3, "nominal", 10, 0, config=SHORT, batch_size=10, step_episodes=2)
    episodes, steps = _shards(policy, 3, "nominal", SHORT, 0, [0, 1, 4, 10], [1, 2, 4], step_episodes=2)
    assert one.episodes.equals(episodes) and one.steps.equals(steps)
    distances = set(one.episodes.column("final_distance").to_pylist())
    assert len(distances) == (1 if deterministic else 10)
    assert one.episodes.column("deterministic").to_pylist() == [deterministic] * 10


def test_scenario_columns_and_steps_sample():
    config = EnvConfig(task=TaskParams(horizon=300))
    scripted = DeterministicBaseline(ScriptedPolicy(4, config).act)
    dist = run_episodes(scripted, 4, "disturbance", 3, 0, config=config, step_episodes=2)
    rows = dist.episodes.to_pylist()
    onset = config.disturbance.step
    for row in rows:
        assert row["success"] and row["onset_step"] == onset
        assert row["settling_time"] == row["episode_length"] - onset
        assert row["failed_actuator"] is None and row["failure_step"] is None
        assert row["final_distance"] <= config.task.success_radius
        assert row["min_distance"] == pytest.approx(row["final_distance"])
    steps = pl.from_arrow(dist.steps)
    assert steps["episode"].unique().to_list() == [0, 1]
    first = steps.filter(pl.col("episode") == 0)
    assert first["step"].to_list() == list(range(rows[0]["episode_length"] + 1))
    assert first["time_s"].to_list() == pytest.approx([s * config.task.control_dt for s in first["step"]])
    assert first["nodes"].list.len().unique().to_list() == [39]
    assert first["forces"].list.len().unique().to_list() == [12]
    assert first["distance"][-1] == pytest.approx(rows[0]["final_distance"])
    assert first["reward"][0] is None and first["reward"][1:].sum() == pytest.approx(rows[0]["return"])
    last_nodes = np.array(first["nodes"][-1]).reshape(13, 3)
    assert last_nodes[-1] == pytest.approx([first["tip_x"][-1], first["tip_y"][-1], first["tip_z"][-1]])
    assert first["action_magnitude"][1:].mean() == pytest.approx(rows[0]["mean_action_magnitude"])

    fail = run_episodes(scripted, 4, "actuator_failure", 2, 0, config=config).episodes.to_pylist()
    assert [(r["failed_actuator"], r["failure_step"], r["onset_step"]) for r in fail] == [(1, 0, None)] * 2
    nominal = run_episodes(scripted, 4, "nominal", 2, 0, config=config).episodes.to_pylist()
    assert all(r["settling_time"] is None and r["failed_actuator"] is None for r in nominal)


def test_wilson_interval_and_summary():
    low, high = wilson_interval(np.array([0, 5, 10]), np.array([10, 10, 10]))
    assert low[0] == 0.0 and high[2] == 1.0
    assert low[1] == pytest.approx(0.2366, abs=1e-4) and high[1] == pytest.approx(0.7634, abs=1e-4)
    frame = pl.DataFrame({
        "arch": ["a"] * 4, "episode": [0, 1, 2, 1], "eval_seed": [0] * 4, "success": [True, False, True, False],
        "final_distance": [0.01, 0.5, 0.02, 0.5], "episode_length": [100, 1000, 200, 1000],
        "mean_action_magnitude": [10.0, 20.0, 30.0, 20.0], "settling_time": [70, None, 170, None],
        "unstable": [False] * 4, "return": [1.0, -1.0, 2.0, -1.0],
    })
    row = summarize(frame).row(0, named=True)
    assert row["episodes"] == 3  # episode 1 twice counts once
    assert row["success_rate"] == pytest.approx(2 / 3)
    assert row["final_distance_mean"] == pytest.approx(0.53 / 3)
    assert row["episode_length_sd"] == pytest.approx(np.std([100, 1000, 200], ddof=1))
    assert row["settling_time_mean"] == 120 and row["settled"] == 2
    assert row["action_magnitude_mean"] == 20.0


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump({"budget": "smoke", "env": {"task": {"horizon": 150}},
                                    "budgets": {"smoke": {"evaluate": {"episodes": 6, "curve_episodes": 3,
                                                                       "step_episodes": 1}}}}))
    return path


def test_cli_smoke_lake_summary_and_sql(tmp_path, trained_run, capsys):
    lake, config = tmp_path / "lake", _config(tmp_path)
    assert softarm("evaluate", "--policy", "scripted", "--n", "4", "--scenario", "nominal", "--seed", "0",
                   "--config", str(config), "--out", str(lake), "--quiet") == 0
    for start in ("0", "4"):
        assert softarm("evaluate", "--policy", "random", "--n", "2", "--scenario", "disturbance", "--seed", "1",
                       "--episodes", "4", "--episode-start", start, "--batch-size", "3", "--config", str(config),
                       "--out", str(lake), "--quiet") == 0
    assert softarm("evaluate-curve", "--run", str(trained_run), "--scenario", "nominal", "--seed", "0",
                   "--config", str(config), "--out", str(lake), "--quiet", "--expect-arch", "mappo") == 0
    assert softarm("lake", "ingest-training", "--run", str(trained_run), "--arch", "mappo", "--n", "3",
                   "--seed", "1", "--out", str(lake)) == 0
    capsys.readouterr()

    files = sorted(p.relative_to(lake).as_posix() for p in lake.rglob("*.parquet"))
    assert "episodes/arch=scripted/n=4/seed=0/scenario=nominal/update=0/part-000000-000005-seed0-mean.parquet" in files
    assert "episodes/arch=random/n=2/seed=1/scenario=disturbance/update=0/part-000004-000007-seed1.parquet" in files
    assert "steps/arch=random/n=2/seed=1/scenario=disturbance/update=0/part-000000-000003-seed1.parquet" in files
    assert "training/arch=mappo/n=3/seed=1/part-0.parquet" in files
    assert not any("steps/arch=random" in f and "000004" in f for f in files)  # no sampled episode there

    summary = lake_summary(lake)
    cells = {(r["arch"], r["n"], r["update"]): r["episodes"] for r in summary.iter_rows(named=True)}
    assert cells == {("scripted", 4, 0): 6, ("random", 2, 0): 8, ("mappo", 3, 2): 3, ("mappo", 3, 3): 3}
    assert summary.filter(pl.col("arch") == "scripted")["success_rate"].item() == 1.0

    assert softarm("lake", "summary", "--lake", str(lake), "--where", "arch = 'random' AND n = 2",
                   "--format", "csv") == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("arch,n,seed,scenario,update,deterministic,episodes,success_rate")
    assert len(out) == 2 and out[1].startswith("random,2,1,disturbance,0,false,8,0.0")

    assert softarm("lake", "sql", "SELECT scenario, count(*) AS c FROM episodes GROUP BY ALL ORDER BY ALL",
                   "--lake", str(lake), "--format", "json") == 0
    assert json.loads(capsys.readouterr().out) == [{"scenario": "disturbance", "c": 8}, {"scenario": "nominal", "c": 12}]
    got = sql(lake, "SELECT count(*) AS c, max(step) AS s FROM steps WHERE arch = 'random'")
    assert got.row(0) == (151, 150)  # episode 0 only (step_episodes 1): 150 steps + the rest state
    assert sql(lake, "SELECT max(update) AS u FROM training").item() == 3


BAD = [
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--episodes", "0"], "--episodes must be >= 1"),
    (["--policy", "random", "--n", "2", "--scenario", "windy", "--episodes", "3"], "--scenario must be one of"),
    (["--policy", "random", "--scenario", "nominal", "--episodes", "3"], "--policy needs --n"),
    (["--checkpoint", "nope.pt", "--scenario", "nominal", "--episodes", "3"], "checkpoint nope.pt does not exist"),
    (["CKPT", "--scenario", "nominal", "--episodes", "3", "--expect-arch", "ppo"], "is arch 'mappo', expected 'ppo'"),
    (["CKPT", "--scenario", "nominal", "--episodes", "3", "--n", "4"], "has n=3, expected n=4"),
    (["CKPT", "--scenario", "nominal", "--episodes", "3", "--expect-n", "0"], "--expect-n must be in 1..12, got 0"),
    (["CKPT", "--scenario", "nominal", "--episodes", "3", "--update", "2"], "--update labels baselines only"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--seed", "-3"], "--seed must be >= 0, got -3"),
    (["--policy", "random", "--n", "13", "--scenario", "nominal"], "--n must be in 1..12, got 13"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--seed-label", "-1"], "--seed-label must be >= 0"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--update", "-5"], "--update must be >= 0, got -5"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--episode-start", "-1"], "--episode-start must be >= 0"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--batch-size", "0"], "--batch-size must be >= 1"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--step-episodes", "-1"], "--step-episodes must be >= 0"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--budget", "huge"], "--budget must be one of smoke, default, paper; got 'huge'"),
]


@pytest.mark.parametrize("argv, message", BAD)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, trained_run, capsys, argv, message):
    if argv[0] == "CKPT":
        argv = ["--checkpoint", str(trained_run / "checkpoints" / "update_00003.pt"), *argv[1:]]
    lake = tmp_path / "lake"
    assert softarm("evaluate", "--seed", "0", "--episodes", "1", *argv, "--out", str(lake), "--quiet") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and err[0].startswith("softarm evaluate: error:")
    assert not lake.exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--run", "RUN", "--seed", "-1"], "--seed must be >= 0, got -1"),
        (["--run", "RUN", "--seed", "0", "--seed-label", "-2"], "--seed-label must be >= 0, got -2"),
        (["--run", "RUN", "--seed", "0", "--n", "0"], "--n must be in 1..12, got 0"),
        (["--run", "RUN", "--seed", "0", "--n", "4"], "has n=3, expected n=4"),
        (["--run", "nope", "--seed", "0"], "run directory nope does not exist"),
    ],
)
def test_bad_curve_arguments_are_one_line_naming_the_flag(tmp_path, trained_run, capsys, argv, message):
    argv = [str(trained_run) if a == "RUN" else a for a in argv]
    lake = tmp_path / "lake"
    assert softarm("evaluate-curve", *argv, "--scenario", "nominal", "--episodes", "2", "--out", str(lake),
                   "--quiet") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and err[0].startswith("softarm evaluate-curve: error:")
    assert not lake.exists()


def test_mlflow_run_nested_under_training_run(tmp_path, trained_run, monkeypatch, capsys):
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{trained_run.parent / 'mlflow.db'}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.delenv("SOFTARM_NO_MLFLOW")
    lake = tmp_path / "lake"
    ckpt = trained_run / "checkpoints" / "update_00003.pt"
    assert softarm("evaluate", "--checkpoint", str(ckpt), "--scenario", "nominal", "--episodes", "2", "--seed", "0",
                   "--config", str(_config(tmp_path)), "--out", str(lake), "--quiet") == 0
    parent = json.loads((trained_run / "train_summary.json").read_text())["mlflow_run_id"]
    client = MlflowClient(uri)
    runs = client.search_runs([client.get_run(parent).info.experiment_id],
                              f"tags.`mlflow.parentRunId` = '{parent}'")
    assert len(runs) == 1
    run = runs[0]
    assert run.data.tags["softarm.lake_partition"] == str(
        (lake / "episodes/arch=mappo/n=3/seed=1/scenario=nominal/update=3").resolve())
    assert run.data.metrics["episodes"] == 2 and "success_rate" in run.data.metrics
    assert run.data.params["arch"] == "mappo" and run.data.params["eval_seed"] == "0"


def test_lake_log_mlflow_logs_each_evaluation_once_nested_under_its_training(tmp_path, trained_run, monkeypatch):
    import shutil

    from mlflow.tracking import MlflowClient

    db = tmp_path / "mlflow.db"
    shutil.copy(trained_run.parent / "mlflow.db", db)
    uri = f"sqlite:///{db}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    lake, config = tmp_path / "lake", str(_config(tmp_path))
    ckpt = str(trained_run / "checkpoints" / "update_00003.pt")
    for scenario in ("nominal", "disturbance"):
        assert softarm("evaluate", "--checkpoint", ckpt, "--scenario", scenario, "--episodes", "2", "--seed", "0",
                       "--config", config, "--out", str(lake), "--quiet") == 0
    assert softarm("evaluate", "--policy", "random", "--n", "3", "--scenario", "nominal", "--episodes", "2",
                   "--seed", "0", "--config", config, "--out", str(lake), "--quiet") == 0
    monkeypatch.delenv("SOFTARM_NO_MLFLOW")
    out = tmp_path / "logged.json"
    for _ in range(2):  # logging again replaces the runs instead of doubling them
        assert softarm("lake", "log-mlflow", "--lake", str(lake), "--runs", str(trained_run.parent / "{arch}"),
                       "--out", str(out)) == 0
    assert len(json.loads(out.read_text())) == 3
    parent = json.loads((trained_run / "train_summary.json").read_text())["mlflow_run_id"]
    client = MlflowClient(uri)
    runs = client.search_runs([client.get_run(parent).info.experiment_id], "tags.`softarm.kind` = 'evaluation'")
    runs = [r for r in runs if r.data.tags["softarm.lake_partition"].startswith(str(lake.resolve()))]
    assert len(runs) == 3
    nested = sorted(r.data.params["scenario"] for r in runs if r.data.tags.get("mlflow.parentRunId") == parent)
    assert nested == ["disturbance", "nominal"]
    assert all(r.data.metrics["episodes"] == 2 for r in runs)


def test_unreachable_mlflow_store_only_warns(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://127.0.0.1:9")
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_TIMEOUT", "2")
    monkeypatch.delenv("SOFTARM_NO_MLFLOW")
    lake = tmp_path / "lake"
    assert softarm("evaluate", "--policy", "scripted", "--n", "2", "--scenario", "nominal", "--episodes", "2",
                   "--seed", "0", "--config", str(_config(tmp_path)), "--out", str(lake), "--quiet") == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "MLflow store" in line]
    assert len(warnings) == 1 and "the evaluation goes on" in warnings[0]
    assert len(list((lake / "episodes").rglob("*.parquet"))) == 1


STALLED_EVALUATION = """
import os, sys, time
from softarm import cli
real_replace, count = os.replace, [0]
def stalled_replace(src, dst):
    count[0] += 1
    if count[0] == int(sys.argv[1]):  # this lake file is whole in its temporary: hold until killed
        print("writing", flush=True)
        time.sleep(120)
    real_replace(src, dst)
os.replace = stalled_replace
sys.exit(cli.main(sys.argv[2:]))
"""


@pytest.mark.parametrize("stall", [1, 2], ids=["steps-file", "episodes-file"])
def test_sigkill_during_an_evaluation_leaves_no_partial_file_and_a_rerun_completes(tmp_path, stall):
    import os
    import signal
    import subprocess
    import sys

    import pyarrow.parquet as pq

    from softarm.lake.query import table_files

    argv = ["evaluate", "--policy", "random", "--n", "2", "--scenario", "nominal", "--seed", "3", "--episodes", "4",
            "--step-episodes", "2", "--config", str(_config(tmp_path)), "--quiet", "--no-mlflow"]
    lake = tmp_path / "lake"
    script = tmp_path / "stalled.py"
    script.write_text(STALLED_EVALUATION)
    proc = subprocess.Popen([sys.executable, str(script), str(stall), *argv, "--out", str(lake)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    visible = {t: table_files(lake, t) for t in ("steps", "episodes")}  # each checked: the table's schema, readable
    assert [len(visible["steps"]), len(visible["episodes"])] == [stall - 1, 0]  # steps first, episodes never alone
    for path in visible["steps"]:
        assert pq.read_table(path).num_rows == 2 * 151
    assert len(list((lake / ".tmp").iterdir())) == 1  # the killed writer's temporary, hidden from every reader

    assert softarm(*argv, "--out", str(lake)) == 0
    assert softarm(*argv, "--out", str(tmp_path / "reference")) == 0
    assert list((lake / ".tmp").iterdir()) == []  # the rerun cleared the dead writer's temporary
    for table in ("steps", "episodes"):
        (got,), (want,) = table_files(lake, table), table_files(tmp_path / "reference", table)
        assert got.relative_to(lake) == want.relative_to(tmp_path / "reference")
        assert pq.read_table(got).equals(pq.read_table(want))
