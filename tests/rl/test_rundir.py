"""RunDir: the layout of a run folder and the reading and writing of its files."""

import math
import os
import signal
import subprocess
import sys

import polars as pl
import pytest

from softarm.lake.schema import TRAINING
from softarm.layout import RUNS
from softarm.rl.checkpoint import save_checkpoint
from softarm.rl.rundir import RunDir


def row(update: int, **changes) -> dict:
    values = {c: float(update) for c in TRAINING.schema.names} | {"update": update, "env_steps": 64 * update}
    return values | changes


def test_paths_and_patterns(tmp_path):
    run = RunDir(tmp_path)
    assert run.checkpoint(7) == tmp_path / "checkpoints" / "update_00007.pt"
    assert run.resume_checkpoint(12345) == tmp_path / "resume" / "update_12345.pt"
    assert (run.metrics, run.progress_metrics) == (
        tmp_path / "metrics.parquet",
        tmp_path / "resume" / "metrics.parquet",
    )
    assert (run.summary, run.tracking) == (tmp_path / "train_summary.json", tmp_path / "tracking.json")
    assert RunDir.of_checkpoint(run.checkpoint(3)).root == tmp_path
    pattern = RunDir(RUNS)  # how the workflow's rules use it: paths stay wildcard patterns
    assert str(pattern.checkpoint(300)) == "results/runs/{arch}/n{n}/seed{seed}/checkpoints/update_00300.pt"
    assert str(pattern) == RUNS


def test_checkpoints_are_listed_oldest_first_and_other_files_ignored(tmp_path):
    run = RunDir(tmp_path)
    assert run.checkpoints() == [] and run.resume_checkpoints() == []
    for update in (10, 2, 100000):
        save_checkpoint(run.checkpoint(update), {"update": update})
    (run.checkpoint_dir / "update_3.pt").write_bytes(b"")  # too few digits: not a checkpoint name
    (run.checkpoint_dir / "notes.txt").write_text("x")
    assert [u for u, _ in run.checkpoints()] == [2, 10, 100000]
    assert run.checkpoints()[0][1] == run.checkpoint(2)


def test_newest_valid_checkpoint_skips_damaged_ones_across_both_folders(tmp_path, capsys):
    run = RunDir(tmp_path)
    assert run.newest_valid_checkpoint() is None
    save_checkpoint(run.checkpoint(2), {"update": 2})
    save_checkpoint(run.resume_checkpoint(3), {"update": 3})
    assert run.newest_valid_checkpoint()["update"] == 3
    run.resume_checkpoint(4).write_bytes(b"damaged")
    assert run.newest_valid_checkpoint()["update"] == 3
    assert f"skipping checkpoint {run.resume_checkpoint(4)}" in capsys.readouterr().err


def test_prune_resume_keeps_the_newest(tmp_path):
    run = RunDir(tmp_path)
    for update in (1, 2, 3):
        save_checkpoint(run.resume_checkpoint(update), {"update": update})
    run.prune_resume(keep=3)
    assert [u for u, _ in run.resume_checkpoints()] == [3]


def test_remove_stale_temp_files_only_removes_temporaries(tmp_path):
    run = RunDir(tmp_path)
    save_checkpoint(run.checkpoint(2), {"update": 2})
    run.resume_dir.mkdir()
    temporaries = [
        run.checkpoint_dir / ".update_00004.pt.abc.tmp",
        run.resume_dir / ".metrics.parquet.x.tmp",
        run.resume_dir / ".update_00005.pt.link.tmp",
    ]
    for tmp in temporaries:
        tmp.write_bytes(b"partial")
    run.remove_stale_temp_files()
    assert not any(tmp.exists() for tmp in temporaries)
    assert run.checkpoint(2).is_file()


def test_set_aside_moves_every_run_file_and_replaces_an_older_stale(tmp_path):
    run = RunDir(tmp_path)
    save_checkpoint(run.checkpoint(2), {"update": 2})
    save_checkpoint(run.resume_checkpoint(3), {"update": 3})
    run.write_metrics([row(1)])
    run.write_summary({"updates": 1})
    run.write_tracking("abc", "sqlite:///x.db")
    (tmp_path / "unrelated.txt").write_text("mine")
    run.stale_dir.mkdir()
    (run.stale_dir / "older.txt").write_text("old")
    stale = run.set_aside()
    assert sorted(p.name for p in stale.iterdir()) == sorted(
        ["checkpoints", "resume", "metrics.parquet", "train_summary.json", "tracking.json"]
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stale", "unrelated.txt"]
    assert RunDir(stale).read_tracking() == {"run_id": "abc", "tracking_uri": "sqlite:///x.db"}


def test_metrics_have_the_lake_training_columns(tmp_path):
    run = RunDir(tmp_path)
    run.write_metrics([row(1), row(2, entropy=math.nan)])
    frame = run.read_metrics()
    assert frame.columns == TRAINING.schema.names and frame.height == 2
    assert frame.schema["update"] == pl.Int64 and frame.schema["entropy"] == pl.Float64
    assert math.isnan(frame["entropy"][1])
    with pytest.raises(KeyError, match="samples_per_s"):
        run.write_metrics([{k: v for k, v in row(1).items() if k != "samples_per_s"}])
    with pytest.raises(ValueError, match="training.update must not hold nulls"):
        run.write_metrics([row(1) | {"update": None}])
    assert run.read_metrics().height == 2  # the failed writes lost nothing


def test_progress_timings_by_update_and_a_damaged_file_costs_only_timings(tmp_path):
    run = RunDir(tmp_path)
    assert run.read_progress_timings() == {}
    run.resume_dir.mkdir()
    run.write_progress([row(1, wall_time_s=0.5), row(2, wall_time_s=1.5)])
    timings = run.read_progress_timings()
    assert sorted(timings) == [1, 2] and timings[2]["wall_time_s"] == 1.5 and "entropy" not in timings[2]
    run.progress_metrics.write_bytes(b"not parquet")
    assert run.read_progress_timings() == {}


def test_summary_and_tracking_files(tmp_path):
    run = RunDir(tmp_path)
    assert run.read_summary() is None and run.mlflow_run_id() is None and run.read_tracking() == {}
    run.write_summary({"mlflow_run_id": "r1", "wall_time_s": math.nan})
    assert run.mlflow_run_id() == "r1" and math.isnan(run.read_summary()["wall_time_s"])
    run.summary.write_text("{truncated")
    assert run.read_summary() is None


@pytest.mark.parametrize("text", ["", "{truncated", "[1, 2]", "null"])
def test_a_damaged_tracking_file_is_named_and_read_as_absent(tmp_path, capsys, text):
    """It only names the MLflow run to reopen: resuming goes on, without it, and says so."""
    run = RunDir(tmp_path)
    run.tracking.write_text(text)
    assert run.read_tracking() == {}
    assert capsys.readouterr().err == (
        f"softarm: warning: {run.tracking} is not a JSON mapping; read as absent (a new MLflow run)\n"
    )


def test_newest_valid_checkpoint_falls_back_from_one_whose_checksum_fails(tmp_path, capsys):
    import torch

    from tests.rl.rl_helpers import flip_tensor_bytes

    run = RunDir(tmp_path)
    save_checkpoint(run.checkpoint(2), {"update": 2, "weights": torch.ones(256)})
    save_checkpoint(run.resume_checkpoint(3), {"update": 3, "weights": torch.ones(256)})
    flip_tensor_bytes(run.resume_checkpoint(3))
    assert run.newest_valid_checkpoint()["update"] == 2
    err = capsys.readouterr().err
    assert err == (
        f"softarm train: warning: skipping checkpoint {run.resume_checkpoint(3)} is corrupted: "
        "its contents do not match the checksum written with it\n"
    )


def test_a_run_folder_has_one_writer_and_the_lock_is_named_by_its_pid(tmp_path):
    run = RunDir(tmp_path / "run")
    with run.locked():
        assert run.lock_file.read_text() == f"{os.getpid()}\n"
        with pytest.raises(ValueError, match=rf"^run folder {run.root} in use by pid {os.getpid()}$"):
            with run.locked():  # another open file description: flock refuses it, even in this process
                pass
        run.set_aside()  # not a run file: the lock stays where the next writer looks for it
        assert run.lock_file.is_file() and not (run.stale_dir / "train.lock").exists()
    with run.locked():  # released with the first
        pass


def test_the_lock_dies_with_a_killed_holder(tmp_path):
    """SIGKILL leaves ``train.lock`` behind, but not its lock: the rerun resumes."""
    run = RunDir(tmp_path / "run")
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"from softarm.rl.rundir import RunDir\nwith RunDir({str(run.root)!r}).locked():\n"
            "    print('held', flush=True)\n    import time; time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline() == "held\n"
        with pytest.raises(ValueError, match=f"in use by pid {holder.pid}$"):
            with run.locked():
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    with run.locked():
        assert run.lock_file.read_text() == f"{os.getpid()}\n"


def test_a_planted_lock_link_is_not_followed(tmp_path):
    run, elsewhere = RunDir(tmp_path / "run"), tmp_path / "elsewhere"
    run.root.mkdir()
    run.lock_file.symlink_to(elsewhere)
    with pytest.raises(OSError):
        with run.locked():
            pass
    assert not elsewhere.exists()
