import json
import os
import subprocess

import polars as pl

from softarm.rl.train import METRIC_COLUMNS, resolve_spec, train
from softarm.tracking import Tracker

from tests.rl.rl_helpers import ROOT, train_command, write_config

TINY = {"updates": 3, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 2}


def test_unreachable_store_does_not_stop_training(tmp_path, monkeypatch, capsys):
    (tmp_path / "a_file").write_text("not a folder")
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'a_file' / 'mlflow.db'}")
    config = write_config(tmp_path / "c.yaml", budget=TINY)
    spec = resolve_spec("ppo", 2, 0, "smoke", config)
    summary = train(spec, tmp_path / "run", progress=False, tracker=Tracker(attempts=2, backoff_s=0.01))
    err = capsys.readouterr().err
    assert err.count("MLflow store") == 1 and "metrics.parquet" in err
    assert summary["mlflow_run_id"] is None and summary["updates"] == 3
    frame = pl.read_parquet(tmp_path / "run" / "metrics.parquet")
    assert frame.columns == list(METRIC_COLUMNS) and frame.height == 3
    assert frame.schema["update"] == pl.Int64 and frame.schema["entropy"] == pl.Float64


def test_two_trainings_share_one_sqlite_store(tmp_path):
    import mlflow

    uri = f"sqlite:///{tmp_path / 'shared.db'}"
    config = write_config(tmp_path / "c.yaml", budget=TINY)
    env = {"MLFLOW_TRACKING_URI": uri}
    procs = [subprocess.Popen(train_command(tmp_path / f"run{i}", config, n=2 + i), cwd=ROOT, env={**os.environ, **env},
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(2)]
    for proc in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        assert "unusable" not in err
    ids = [json.loads((tmp_path / f"run{i}" / "train_summary.json").read_text())["mlflow_run_id"] for i in range(2)]
    assert all(ids) and ids[0] != ids[1]
    client = mlflow.tracking.MlflowClient(uri)
    for i, run_id in enumerate(ids):
        run = client.get_run(run_id)
        assert run.info.status == "FINISHED"
        assert run.data.tags["n"] == str(2 + i) and run.data.tags["arch"] == "ppo" and "config_hash" in run.data.tags
        assert run.data.params["train.clip"] == "0.2"
        assert len(client.get_metric_history(run_id, "entropy")) == 3


def test_tracker_sends_metrics_periodically_and_skips_nan(tmp_path):
    import mlflow

    uri = f"sqlite:///{tmp_path / 'm.db'}"
    tracker = Tracker(uri, flush_every_s=0.0)
    run_id = tracker.start("t", params={"a": {"b": 1}}, tags={"arch": "ppo"})
    tracker.log_metrics({"x": 1.0, "y": float("nan")}, step=1)
    client = mlflow.tracking.MlflowClient(uri)
    assert [m.value for m in client.get_metric_history(run_id, "x")] == [1.0]  # sent before finish
    assert client.get_metric_history(run_id, "y") == []
    assert client.get_run(run_id).data.params == {"a.b": "1"}
    tracker.finish()
    assert client.get_run(run_id).info.status == "FINISHED"


def test_sigterm_marks_the_mlflow_run_killed(tmp_path):
    import signal
    import time

    import mlflow

    uri = f"sqlite:///{tmp_path / 'm.db'}"
    config = write_config(tmp_path / "c.yaml", budget={**TINY, "updates": 100000, "checkpoint_every": 1000})
    out = tmp_path / "run"
    proc = subprocess.Popen(train_command(out, config), cwd=ROOT, env={**os.environ, "MLFLOW_TRACKING_URI": uri},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (out / "tracking.json").exists():
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    run_id = json.loads((out / "tracking.json").read_text())["run_id"]
    assert mlflow.tracking.MlflowClient(uri).get_run(run_id).info.status == "KILLED"
