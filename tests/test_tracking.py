import contextlib
import json
import os
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import polars as pl
import pytest

from softarm.rl.provenance import PROVENANCE_KEYS, code_hash
from softarm.rl.rundir import RunDir
from softarm.rl.train import METRIC_COLUMNS, resolve_spec, train
from softarm.tracking import EXPERIMENT, Tracker, ensure_experiment, ensure_training_run
from tests.rl.rl_helpers import ROOT, train_command, write_config

TINY = {"updates": 3, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 2}


def test_unreachable_store_does_not_stop_training(tmp_path, monkeypatch, capsys):
    (tmp_path / "a_file").write_text("not a folder")
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'a_file' / 'mlflow.db'}")
    config = write_config(tmp_path / "c.yaml", budget=TINY)
    spec = resolve_spec("ppo", 2, 0, "smoke", config)
    summary = train(spec, tmp_path / "run", progress=False, tracker=Tracker(attempts=2, backoff_s=0.01, timeout_s=5))
    err = capsys.readouterr().err
    assert err.count("MLflow store") == 1 and "metrics.parquet" in err
    assert summary["mlflow_run_id"] is None and summary["updates"] == 3
    assert summary["precision"] == spec.hparams.precision == "fp32"
    assert tuple(summary["provenance"]) == PROVENANCE_KEYS and summary["provenance"]["code_hash"] == code_hash()
    assert summary["provenance"]["observation"] == "full" and summary["provenance"]["budget"] == "smoke"
    frame = pl.read_parquet(tmp_path / "run" / "metrics.parquet")
    assert frame.columns == list(METRIC_COLUMNS) and frame.height == 3
    assert frame.schema["update"] == pl.Int64 and frame.schema["entropy"] == pl.Float64


def test_two_trainings_share_one_sqlite_store(tmp_path):
    import mlflow

    uri = f"sqlite:///{tmp_path / 'shared.db'}"
    config = write_config(tmp_path / "c.yaml", budget=TINY)
    env = {"MLFLOW_TRACKING_URI": uri}
    procs = [
        subprocess.Popen(
            train_command(tmp_path / f"run{i}", config, n=2 + i),
            cwd=ROOT,
            env={**os.environ, **env},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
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
        assert run.data.params["provenance.code_hash"] == code_hash()
        assert run.data.params["provenance.precision"] == "fp32" and run.data.params["provenance.reward"] == "team"
        assert len(client.get_metric_history(run_id, "entropy")) == 3


def test_a_training_the_store_missed_is_logged_from_its_files_as_it_would_have_logged_itself(tmp_path):
    import mlflow

    uri = f"sqlite:///{tmp_path / 'm.db'}"
    spec = resolve_spec("ppo", 2, 0, "smoke", write_config(tmp_path / "c.yaml", budget=TINY))
    itself = train(spec, tmp_path / "logged", progress=False, tracker=Tracker(uri))["mlflow_run_id"]
    missed = train(spec, tmp_path / "missed", progress=False, tracker=Tracker("garbage://nowhere", attempts=1))
    assert missed["mlflow_run_id"] is None
    run_id = ensure_training_run(RunDir(tmp_path / "missed"), Tracker(uri))
    assert run_id is not None and ensure_training_run(RunDir(tmp_path / "missed"), Tracker(uri)) == run_id  # once
    client = mlflow.tracking.MlflowClient(uri)
    backfilled, own = client.get_run(run_id), client.get_run(itself)
    assert backfilled.info.run_name == own.info.run_name == "ppo-n2-s0"
    assert backfilled.data.tags["softarm.logged_from"] == "metrics.parquet"

    def ours(run) -> dict[str, str]:
        return {k: v for k, v in run.data.tags.items() if not k.startswith(("mlflow.", "softarm."))}

    assert ours(backfilled) == ours(own) and ours(own)["budget"] == "smoke"
    assert [m.step for m in client.get_metric_history(run_id, "entropy")] == [1, 2, 3]


def test_opening_a_sqlite_store_waits_for_another_job_building_it(tmp_path, capsys, monkeypatch):
    """The race the test above meets under load: a second job must not migrate a file the first is building."""
    import fcntl
    import threading

    uri = f"sqlite:///{tmp_path / 'new.db'}"
    with open(tmp_path / "new.db.lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # another job opening the store
        assert Tracker(uri, open_timeout_s=0.3).open_experiment() is None
        assert "another job has been opening it" in capsys.readouterr().err
        assert not (tmp_path / "new.db").exists()
        opened: list[str | None] = []
        waiter = threading.Thread(target=lambda: opened.append(Tracker(uri).open_experiment()))
        waiter.start()
        waiter.join(1.0)
        assert waiter.is_alive() and not (tmp_path / "new.db").exists()
        fcntl.flock(held, fcntl.LOCK_UN)
        waiter.join(120)
    assert opened and opened[0] is not None and "unusable" not in capsys.readouterr().err

    def lock_is_held() -> bool:
        with open(tmp_path / "other.db.lock", "a") as probe:
            try:
                fcntl.flock(probe, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(probe, fcntl.LOCK_UN)
            return False

    other = f"sqlite:///{tmp_path / 'other.db'}"
    # Held while the first opening builds the file; free while it and a later one open the built file.
    import softarm.tracking.opening as opening

    build, held_while_building = opening._build_sqlite, []
    monkeypatch.setattr(opening, "_build_sqlite", lambda *a: (held_while_building.append(lock_is_held()), build(*a)))
    first = Tracker(other)
    assert first._call("probe", lambda: (ensure_experiment(first._get_client()), lock_is_held())[1]) is False
    assert held_while_building == [True]
    assert Tracker(other)._call("probe", lock_is_held) is False and held_while_building == [True]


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
    proc = subprocess.Popen(
        train_command(out, config),
        cwd=ROOT,
        env={**os.environ, "MLFLOW_TRACKING_URI": uri},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while not (out / "tracking.json").exists():
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    run_id = json.loads((out / "tracking.json").read_text())["run_id"]
    assert mlflow.tracking.MlflowClient(uri).get_run(run_id).info.status == "KILLED"


def _init_tracking(tmp_path, uri):
    out = tmp_path / "experiment.json"
    start = time.monotonic()
    proc = subprocess.run(
        [str(Path(sys.executable).parent / "softarm"), "workflow", "init-tracking", "--uri", uri, "--out", str(out)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return proc, time.monotonic() - start, out


@pytest.mark.parametrize("uri", ["garbage://::nowhere", "http://127.0.0.1:9"])
def test_init_tracking_on_a_bad_store_warns_once_and_goes_on(tmp_path, uri):
    proc, elapsed, out = _init_tracking(tmp_path, uri)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"softarm: warning: MLflow store {uri} unusable"), proc.stderr
    assert json.loads(out.read_text()) == {"tracking_uri": uri, "experiment": "softarm", "experiment_id": None}
    assert elapsed < 60  # mlflow's import included; before the time bound this one hung for minutes


def test_init_tracking_tags_the_experiment_so_the_ui_shows_runs(tmp_path):
    import mlflow

    uri = f"sqlite:///{tmp_path / 'old.db'}"
    client = mlflow.tracking.MlflowClient(uri)
    old_id = client.create_experiment(EXPERIMENT)  # a store made before the tag existed
    proc, _, out = _init_tracking(tmp_path, uri)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert json.loads(out.read_text())["experiment_id"] == old_id
    assert client.get_experiment(old_id).tags["mlflow.experimentKind"] == "custom_model_development"
    fresh = f"sqlite:///{tmp_path / 'new.db'}"
    experiment_id = Tracker(fresh).open_experiment()
    tags = mlflow.tracking.MlflowClient(fresh).get_experiment(experiment_id).tags
    assert tags["mlflow.experimentKind"] == "custom_model_development"


def test_held_sqlite_lock_costs_a_training_seconds_not_minutes(tmp_path, capsys):
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    assert Tracker(uri).open_experiment() is not None
    config = write_config(tmp_path / "c.yaml", budget=TINY)
    spec = resolve_spec("ppo", 2, 0, "smoke", config)
    capsys.readouterr()
    with sqlite3.connect(tmp_path / "m.db", isolation_level=None) as lock:
        lock.execute("BEGIN EXCLUSIVE")  # another process holding the store (MLflow waits 20 s per statement)
        start = time.monotonic()
        tracker = Tracker(uri, timeout_s=3, open_timeout_s=3)
        summary = train(spec, tmp_path / "run", progress=False, tracker=tracker)
        elapsed = time.monotonic() - start
        lock.execute("ROLLBACK")
    err = capsys.readouterr().err
    assert err.count("warning: MLflow store") == 1 and ("database is locked" in err or "no answer" in err), err
    assert summary["mlflow_run_id"] is None and summary["updates"] == 3
    assert elapsed < 60, elapsed  # before the bound: 132 s of retries here


def test_a_store_that_never_answers_is_given_up_in_bounded_time(capsys):
    with socket.socket() as server:  # accepts connections, never replies
        server.bind(("127.0.0.1", 0))
        server.listen(8)
        uri = f"http://127.0.0.1:{server.getsockname()[1]}"
        start = time.monotonic()
        assert Tracker(uri, timeout_s=3).start("t", params={}, tags={}) is None
        elapsed = time.monotonic() - start
    err = capsys.readouterr().err
    assert err.count("warning: MLflow store") == 1 and uri in err
    assert elapsed < 30, elapsed


KILL_MID_BUILD = """
import os, signal, sys
import sqlalchemy

statements = 0


@sqlalchemy.event.listens_for(sqlalchemy.engine.Engine, "after_cursor_execute")
def kill_mid_build(*args):
    global statements
    statements += 1
    if statements == int(sys.argv[2]):  # inside the migrations, which take a minute under load
        os.kill(os.getpid(), signal.SIGKILL)


from softarm.tracking import Tracker

Tracker(sys.argv[1]).open_experiment()
"""


def test_a_kill_while_a_new_sqlite_store_is_built_leaves_none_half_built(tmp_path, capsys):
    """Killed at the 900th of its ~1700 statements, MLflow 3 left a file every later opening failed on
    ("table _alembic_tmp_experiments already exists"): tracking was off for good."""
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    kill = [sys.executable, "-c", KILL_MID_BUILD, uri, "900"]
    proc = subprocess.run(kill, cwd=ROOT, capture_output=True, timeout=300)
    assert proc.returncode == -9, proc.stderr.decode()[-2000:]
    assert not (tmp_path / "mlflow.db").exists()  # only its temporary, beside it
    assert Tracker(uri).open_experiment() is not None
    assert "unusable" not in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mlflow.db", "mlflow.db.lock"]  # the temporary removed
    assert Tracker(uri).start("after", params={}, tags={}) is not None


STORE_GOES_AWAY = """
import os, sys
from softarm.tracking import Tracker

folder = sys.argv[1]
tracker = Tracker(f"sqlite:///{folder}/m.db", flush_every_s=0.0, timeout_s=3)
assert tracker.start("run", params={"a": 1}, tags={}) is not None
tracker.log_metrics({"m": 1.0}, step=1)
os.rename(f"{folder}/m.db", f"{folder}/gone.db")  # the store goes away: every later statement fails
os.mkdir(f"{folder}/m.db")
for step in range(2, 30):
    tracker.log_metrics({"m": float(step)}, step=step)
tracker.finish()
assert not tracker.enabled
"""


def test_a_store_that_goes_away_mid_run_is_one_warning_in_the_job_log(tmp_path):
    """MLflow logs each failed statement with a traceback: 346 lines here before (a PostgreSQL
    stopped mid-run, 646 lines and 11 tracebacks)."""
    proc = subprocess.run(
        [sys.executable, "-c", STORE_GOES_AWAY, str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("softarm: warning: MLflow store sqlite:///"), proc.stderr[-3000:]
    assert "readonly database" in lines[0] or "unable to open" in lines[0]


@pytest.mark.parametrize("held", ["the store's lock", "the building job's lock"])
def test_sigterm_while_opening_a_locked_store_wins_within_seconds(tmp_path, capsys, held):
    """Before, the opening ran to its bound (35 s in a training, over Slurm's 30 s KillWait)."""
    import fcntl
    import signal
    import threading

    from softarm.tracking import STOP_GRACE_S

    uri = f"sqlite:///{tmp_path / 'm.db'}"
    assert Tracker(uri).open_experiment() is not None
    received: list[int] = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: received.append(signum))
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGTERM))
    try:
        with contextlib.ExitStack() as stack:
            if held == "the store's lock":
                lock = stack.enter_context(sqlite3.connect(tmp_path / "m.db", isolation_level=None))
                lock.execute("BEGIN EXCLUSIVE")  # another process writing (MLflow waits 20 s per statement)
            else:
                (tmp_path / "m.db").unlink()
                building = stack.enter_context(open(tmp_path / "m.db.lock", "a"))
                fcntl.flock(building, fcntl.LOCK_EX)  # another job building the store
            capsys.readouterr()
            start = time.monotonic()
            timer.start()
            assert Tracker(uri, open_timeout_s=20).open_experiment() is None
            elapsed = time.monotonic() - start
            if held == "the store's lock":
                lock.execute("ROLLBACK")
    finally:
        timer.cancel()
        signal.signal(signal.SIGTERM, previous)
    assert received == [signal.SIGTERM]  # delivered, once the store call had let go
    assert elapsed < 0.5 + STOP_GRACE_S + 2, elapsed
    err = capsys.readouterr().err
    assert err.count("warning: MLflow store") == 1 and "stop signal" in err, err


def test_a_trainer_told_to_stop_before_a_store_call_cuts_the_call_short(tmp_path, capsys):
    """A SIGTERM the trainer caught while importing MLflow (seconds under load), before the opening."""
    from softarm.tracking import STOP_GRACE_S

    uri = f"sqlite:///{tmp_path / 'm.db'}"
    assert Tracker(uri).open_experiment() is not None
    capsys.readouterr()
    with sqlite3.connect(tmp_path / "m.db", isolation_level=None) as lock:
        lock.execute("BEGIN EXCLUSIVE")
        tracker = Tracker(uri, open_timeout_s=20)
        tracker.stopping = lambda: True
        start = time.monotonic()
        assert tracker.start("run", params={}, tags={}) is None
        elapsed = time.monotonic() - start
        lock.execute("ROLLBACK")
    assert elapsed < STOP_GRACE_S + 2, elapsed
    assert capsys.readouterr().err.count("warning: MLflow store") == 1
