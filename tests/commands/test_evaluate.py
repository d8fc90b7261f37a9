"""``softarm evaluate`` and ``softarm evaluate-curve``: the lake they write, bad input, MLflow, kills."""

import json
from pathlib import Path

import polars as pl
import pytest
import yaml

from softarm import cli
from softarm.lake.query import sql
from softarm.lake.summary import lake_summary


def softarm(*argv: str) -> int:
    """The ``softarm`` CLI, in process."""
    return cli.main(list(argv))


def evaluate(config: Path | str, out: Path, **flags: object) -> int:
    """``softarm evaluate --FLAG VALUE ... --config CONFIG --out OUT --quiet``, in process
    (``eval_seed=0`` is ``--eval-seed 0``)."""
    argv = [item for flag, value in flags.items() for item in (f"--{flag.replace('_', '-')}", str(value))]
    return softarm("evaluate", *argv, "--config", str(config), "--out", str(out), "--quiet")


@pytest.fixture(autouse=True)
def _no_stray_mlflow(tmp_path, monkeypatch):
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    monkeypatch.setenv("SOFTARM_NO_MLFLOW", "1")


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "config.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "budget": "smoke",
                "env": {"task": {"horizon": 150}},
                "budgets": {"smoke": {"evaluate": {"episodes": 6, "curve_episodes": 3, "step_episodes": 1}}},
            }
        )
    )
    return path


def test_cli_smoke_lake_summary_and_sql(tmp_path, trained_run, capsys):
    lake, config = tmp_path / "lake", _config(tmp_path)
    assert evaluate(config, lake, policy="scripted", n=4, scenario="nominal", eval_seed=0) == 0
    for start in ("0", "4"):
        assert (
            evaluate(
                config,
                lake,
                policy="random",
                n=2,
                scenario="disturbance",
                eval_seed=1,
                episodes=4,
                episode_start=start,
                batch_size=3,
            )
            == 0
        )
    assert (
        softarm(
            "evaluate-curve",
            "--run",
            str(trained_run),
            "--scenario",
            "nominal",
            "--eval-seed",
            "0",
            "--config",
            str(config),
            "--out",
            str(lake),
            "--quiet",
            "--arch",
            "mappo",
        )
        == 0
    )
    assert (
        softarm(
            "lake",
            "ingest-training",
            "--run",
            str(trained_run),
            "--arch",
            "mappo",
            "--n",
            "3",
            "--seed",
            "1",
            "--out",
            str(lake),
        )
        == 0
    )
    capsys.readouterr()

    files = sorted(p.relative_to(lake).as_posix() for p in lake.rglob("*.parquet"))
    assert "episodes/arch=scripted/n=4/seed=0/scenario=nominal/update=0/part-000000-000005-seed0-mean.parquet" in files
    assert "episodes/arch=random/n=2/seed=1/scenario=disturbance/update=0/part-000004-000007-seed1.parquet" in files
    assert "steps/arch=random/n=2/seed=1/scenario=disturbance/update=0/part-000000-000003-seed1.parquet" in files
    assert "training/arch=mappo/n=3/seed=1/part-0.parquet" in files
    provenance = pl.read_parquet(lake / "provenance/arch=mappo/n=3/seed=1/part-0.parquet").row(0, named=True)
    recorded = json.loads((trained_run / "train_summary.json").read_text())["provenance"]
    assert provenance == recorded and provenance["reward"] == "shaped"
    assert not any("steps/arch=random" in f and "000004" in f for f in files)  # no sampled episode there

    summary = lake_summary(lake)
    cells = {(r["arch"], r["n"], r["update"]): r["episodes"] for r in summary.iter_rows(named=True)}
    assert cells == {("scripted", 4, 0): 6, ("random", 2, 0): 8, ("mappo", 3, 2): 3, ("mappo", 3, 3): 3}
    assert summary.filter(pl.col("arch") == "scripted")["success_rate"].item() == 1.0

    assert (
        softarm("lake", "summary", "--lake", str(lake), "--where", "arch = 'random' AND n = 2", "--format", "csv") == 0
    )
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("arch,n,seed,scenario,update,deterministic,episodes,success_rate")
    assert len(out) == 2 and out[1].startswith("random,2,1,disturbance,0,false,8,0.0")

    assert (
        softarm(
            "lake",
            "sql",
            "SELECT scenario, count(*) AS c FROM episodes GROUP BY ALL ORDER BY ALL",
            "--lake",
            str(lake),
            "--format",
            "json",
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out) == [
        {"scenario": "disturbance", "c": 8},
        {"scenario": "nominal", "c": 12},
    ]
    got = sql(lake, "SELECT count(*) AS c, max(step) AS s FROM steps WHERE arch = 'random'")
    assert got.row(0) == (151, 150)  # episode 0 only (step_episodes 1): 150 steps + the rest state
    assert sql(lake, "SELECT max(update) AS u FROM training").item() == 3


def test_mean_action_out_adds_the_episode_a_separate_deterministic_run_writes(tmp_path, trained_run, capsys):
    checkpoint, config = str(trained_run / "checkpoints" / "update_00003.pt"), str(_config(tmp_path))
    common = [
        "evaluate",
        "--checkpoint",
        checkpoint,
        "--scenario",
        "disturbance",
        "--eval-seed",
        "4",
        "--config",
        config,
    ]
    both, alone = tmp_path / "both", tmp_path / "alone"
    assert softarm(*common, "--out", str(both / "lake"), "--mean-action-out", str(both / "mean"), "--quiet") == 0
    assert softarm(*common, "--out", str(alone / "lake"), "--quiet") == 0
    mean_alone = ["--episodes", "1", "--step-episodes", "0", "--deterministic", "--out", str(alone / "mean")]
    assert softarm(*common, *mean_alone, "--quiet") == 0
    capsys.readouterr()
    for lake in ("lake", "mean"):
        files = sorted(p.relative_to(both / lake) for p in (both / lake).rglob("*.parquet"))
        assert files == sorted(p.relative_to(alone / lake) for p in (alone / lake).rglob("*.parquet"))
        for f in files:
            assert pl.read_parquet(both / lake / f).equals(pl.read_parquet(alone / lake / f)), f
    mean = pl.read_parquet(both / "mean" / "episodes")
    assert mean.height == 1 and mean["deterministic"].item() and not (both / "mean" / "steps").exists()
    assert pl.read_parquet(both / "lake" / "episodes").height == 6  # the budget's episodes, sampled


BAD = [
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--episodes", "0"], "--episodes must be >= 1"),
    (["--policy", "random", "--n", "2", "--scenario", "windy", "--episodes", "3"], "--scenario must be one of"),
    (["--policy", "random", "--scenario", "nominal", "--episodes", "3"], "--policy needs --n"),
    (["--checkpoint", "nope.pt", "--scenario", "nominal", "--episodes", "3"], "checkpoint nope.pt does not exist"),
    (["CKPT", "--scenario", "nominal", "--episodes", "3", "--arch", "ppo"], "is arch 'mappo', expected 'ppo'"),
    (["CKPT", "--scenario", "nominal", "--episodes", "3", "--n", "4"], "has n=3, expected n=4"),
    (["CKPT", "--scenario", "nominal", "--episodes", "3", "--n", "0"], "--n must be in 1..12, got 0"),
    (["CKPT", "--scenario", "nominal", "--episodes", "3", "--update", "2"], "--update labels baselines only"),
    (["CKPT", "--scenario", "nominal", "--mean-action-out", "LAKE"], "--mean-action-out must be a lake other than"),
    (
        ["--policy", "scripted", "--n", "2", "--scenario", "nominal", "--mean-action-out", "elsewhere"],
        "--mean-action-out needs --checkpoint",
    ),
    (
        ["--policy", "random", "--n", "2", "--scenario", "nominal", "--eval-seed", "-3"],
        "--eval-seed must be >= 0, got -3",
    ),
    (["--policy", "random", "--n", "13", "--scenario", "nominal"], "--n must be in 1..12, got 13"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--seed-label", "-1"], "--seed-label must be >= 0"),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--update", "-5"], "--update must be >= 0, got -5"),
    (
        ["--policy", "random", "--n", "2", "--scenario", "nominal", "--episode-start", "-1"],
        "--episode-start must be >= 0",
    ),
    (["--policy", "random", "--n", "2", "--scenario", "nominal", "--batch-size", "0"], "--batch-size must be >= 1"),
    (
        ["--policy", "random", "--n", "2", "--scenario", "nominal", "--step-episodes", "-1"],
        "--step-episodes must be >= 0",
    ),
    (
        ["--policy", "random", "--n", "2", "--scenario", "nominal", "--budget", "huge"],
        "--budget must be one of smoke, default, paper; got 'huge'",
    ),
    # Values the lake could not hold (a partition int64 fails every later reader; numpy's seeds end at 2**32 - 1).
    (
        ["--policy", "random", "--n", "2", "--scenario", "nominal", "--seed-label", "99999999999999999999"],
        "--seed-label must be <= 4294967295, got 99999999999999999999",
    ),
    (
        ["--policy", "random", "--n", "2", "--scenario", "nominal", "--eval-seed", str(2**32)],
        "--eval-seed must be <= 4294967295, got 4294967296",
    ),
    (
        ["--policy", "random", "--n", "2", "--scenario", "nominal", "--update", str(2**63)],
        f"--update must be <= {2**63 - 1}, got {2**63}",
    ),
    (
        [
            "--policy",
            "random",
            "--n",
            "2",
            "--scenario",
            "nominal",
            "--episode-start",
            str(2**63 - 1),
            "--episodes",
            "2",
        ],
        "--episodes must be <= 1, got 2",
    ),
    (["CKPT", "--scenario", "nominal", "--seed-label", str(2**32)], "--seed-label must be <= 4294967295"),
    (["CRAFTED", "--scenario", "nominal"], "seed must be an integer in 0..4294967295, got -5"),
]


@pytest.mark.parametrize("argv, message", BAD)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, trained_run, capsys, argv, message):
    if argv[0] == "CKPT":
        argv = ["--checkpoint", str(trained_run / "checkpoints" / "update_00003.pt"), *argv[1:]]
    if argv[0] == "CRAFTED":  # a checkpoint whose training seed no lake partition may hold
        from softarm.rl.checkpoint import load_checkpoint, save_checkpoint

        crafted = tmp_path / "crafted" / "update_00003.pt"
        save_checkpoint(crafted, {**load_checkpoint(trained_run / "checkpoints" / "update_00003.pt"), "seed": -5})
        argv = ["--checkpoint", str(crafted), *argv[1:]]
    lake = tmp_path / "lake"
    argv = [str(lake) if a == "LAKE" else a for a in argv]
    assert softarm("evaluate", "--eval-seed", "0", "--episodes", "1", *argv, "--out", str(lake), "--quiet") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and err[0].startswith("softarm evaluate: error:")
    assert not lake.exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--run", "RUN", "--eval-seed", "-1"], "--eval-seed must be >= 0, got -1"),
        (["--run", "RUN", "--eval-seed", "0", "--seed-label", "-2"], "--seed-label must be >= 0, got -2"),
        (["--run", "RUN", "--eval-seed", "0", "--n", "0"], "--n must be in 1..12, got 0"),
        (["--run", "RUN", "--eval-seed", "0", "--n", "4"], "has n=3, expected n=4"),
        (["--run", "nope", "--eval-seed", "0"], "run directory nope does not exist"),
        (["--run", "RUN", "--eval-seed", "0", "--seed-label", str(2**32)], "--seed-label must be <= 4294967295"),
        (["--run", "RUN", "--eval-seed", str(2**64)], f"--eval-seed must be <= 4294967295, got {2**64}"),
    ],
)
def test_bad_curve_arguments_are_one_line_naming_the_flag(tmp_path, trained_run, capsys, argv, message):
    argv = [str(trained_run) if a == "RUN" else a for a in argv]
    lake = tmp_path / "lake"
    assert (
        softarm("evaluate-curve", *argv, "--scenario", "nominal", "--episodes", "2", "--out", str(lake), "--quiet") == 2
    )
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
    assert evaluate(_config(tmp_path), lake, checkpoint=ckpt, scenario="nominal", episodes=2, eval_seed=0) == 0
    parent = json.loads((trained_run / "train_summary.json").read_text())["mlflow_run_id"]
    client = MlflowClient(uri)
    runs = client.search_runs([client.get_run(parent).info.experiment_id], f"tags.`mlflow.parentRunId` = '{parent}'")
    assert len(runs) == 1
    run = runs[0]
    assert run.data.tags["softarm.lake_partition"] == str(
        (lake / "episodes/arch=mappo/n=3/seed=1/scenario=nominal/update=3").resolve()
    )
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
        assert evaluate(config, lake, checkpoint=ckpt, scenario=scenario, episodes=2, eval_seed=0) == 0
    assert evaluate(config, lake, policy="random", n=3, scenario="nominal", episodes=2, eval_seed=0) == 0
    monkeypatch.delenv("SOFTARM_NO_MLFLOW")
    out = tmp_path / "logged.json"
    for _ in range(2):  # logging again replaces the runs instead of doubling them
        assert (
            softarm(
                "lake",
                "log-mlflow",
                "--lake",
                str(lake),
                "--runs",
                str(trained_run.parent / "{arch}"),
                "--out",
                str(out),
            )
            == 0
        )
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
    assert evaluate(_config(tmp_path), lake, policy="scripted", n=2, scenario="nominal", episodes=2, eval_seed=0) == 0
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

    argv = [
        "evaluate",
        "--policy",
        "random",
        "--n",
        "2",
        "--scenario",
        "nominal",
        "--eval-seed",
        "3",
        "--episodes",
        "4",
        "--step-episodes",
        "2",
        "--config",
        str(_config(tmp_path)),
        "--quiet",
        "--no-mlflow",
    ]
    lake = tmp_path / "lake"
    script = tmp_path / "stalled.py"
    script.write_text(STALLED_EVALUATION)
    proc = subprocess.Popen(
        [sys.executable, str(script), str(stall), *argv, "--out", str(lake)], stdout=subprocess.PIPE, text=True
    )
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


def test_where_the_task_is_drawn_the_mean_action_meets_the_same_episodes(tmp_path, trained_run, capsys):
    config = tmp_path / "drawn.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "budget": "smoke",
                "env": {"task": {"horizon": 30, "target_mode": "sampled"}},
                "budgets": {"smoke": {"evaluate": {"episodes": 4, "curve_episodes": 3, "step_episodes": 1}}},
            }
        )
    )
    checkpoint = str(trained_run / "checkpoints" / "update_00003.pt")
    argv = ["evaluate", "--checkpoint", checkpoint, "--scenario", "nominal", "--eval-seed", "2", "--config"]
    argv += [str(config), "--out", str(tmp_path / "lake"), "--mean-action-out", str(tmp_path / "mean"), "--quiet"]
    assert softarm(*argv) == 0
    capsys.readouterr()
    sampled = pl.read_parquet(tmp_path / "lake" / "episodes").sort("episode")
    mean = pl.read_parquet(tmp_path / "mean" / "episodes").sort("episode")
    assert mean.height == sampled.height == 4 and mean["deterministic"].all() and not sampled["deterministic"].any()
    targets = ["episode", "eval_seed", "target_x", "target_y", "target_z"]
    assert mean.select(targets).equals(sampled.select(targets))  # the same drawn tasks, episode for episode
    assert sampled["target_x"].n_unique() == 4
