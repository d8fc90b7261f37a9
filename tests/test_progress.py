"""Carrying unfinished trainings to another machine: save the newest resume checkpoints, lose the
workflow directory, restore them into a new one, and the trainings finish bit for bit."""

import os
import signal

import pytest

from softarm.layout import WorkflowDir
from softarm.progress import restore, save
from softarm.rl.train import TrainingInterrupted, resolve_spec, train
from tests.rl.rl_helpers import flip_tensor_bytes, write_config
from tests.rl.test_resume import TINY, Offline

FINAL = "checkpoints/update_00005.pt"


def stop_after(update):
    def terminate(step):
        if step == update:
            os.kill(os.getpid(), signal.SIGTERM)

    return Offline(terminate)


@pytest.fixture
def spec(tmp_path):
    return resolve_spec("ppo", 2, 0, "smoke", write_config(tmp_path / "c.yaml", budget=TINY))


def interrupted(spec, workdir, update):
    """The run folder of ``spec`` in ``workdir``, stopped by SIGTERM after ``update``."""
    run = WorkflowDir(workdir).run("ppo", 2, 0)
    with pytest.raises(TrainingInterrupted):
        train(spec, run.root, progress=False, tracker=stop_after(update))
    return run


def test_a_training_restored_on_a_new_machine_finishes_bit_identically(spec, tmp_path):
    train(spec, tmp_path / "reference", progress=False, tracker=Offline())
    interrupted(spec, tmp_path / "old", 3)
    assert save(tmp_path / "old", tmp_path / "progress") == [
        f"saved ppo n=2 seed=0 at update 3 into {tmp_path / 'progress/ppo/n2/seed0'}"
    ]
    assert sorted(p.name for p in (tmp_path / "progress/ppo/n2/seed0").iterdir()) == [
        "metrics.parquet",
        "update_00003.pt",
    ]

    new = WorkflowDir(tmp_path / "new")
    assert restore(tmp_path / "progress", new.root) == [
        f"restored ppo n=2 seed=0 at update 3 into {new.run('ppo', 2, 0)}"
    ]
    assert restore(tmp_path / "progress", new.root) == []  # the run folder holds that state now
    train(spec, new.run("ppo", 2, 0).root, progress=False, tracker=Offline())
    assert (new.run("ppo", 2, 0).root / FINAL).read_bytes() == (tmp_path / "reference" / FINAL).read_bytes()

    # Finished: its copy goes, so the progress folder holds only unfinished trainings.
    assert save(new.root, tmp_path / "progress") == [
        f"removed {tmp_path / 'progress/ppo/n2/seed0'} (ppo n=2 seed=0 has finished)"
    ]
    assert not (tmp_path / "progress/ppo/n2/seed0").exists()


def test_a_newer_save_replaces_the_older_copy_and_a_damaged_state_is_not_saved(spec, tmp_path):
    run = interrupted(spec, tmp_path / "w", 1)
    save(tmp_path / "w", tmp_path / "progress")
    copy = tmp_path / "progress/ppo/n2/seed0"
    assert [p.name for p in copy.glob("*.pt")] == ["update_00001.pt"]

    with pytest.raises(TrainingInterrupted):
        train(spec, run.root, progress=False, tracker=stop_after(3))
    newest = run.resume_checkpoint(3)
    flip_tensor_bytes(newest)
    save(tmp_path / "w", tmp_path / "progress")  # update 3 is damaged: the newest valid one, 2, is saved
    assert [p.name for p in copy.glob("*.pt")] == ["update_00002.pt"]
    assert save(tmp_path / "w", tmp_path / "progress") == []


def test_restore_leaves_a_run_folder_that_is_further_along(spec, tmp_path):
    interrupted(spec, tmp_path / "w", 1)
    save(tmp_path / "w", tmp_path / "progress")
    run = WorkflowDir(tmp_path / "w").run("ppo", 2, 0)
    with pytest.raises(TrainingInterrupted):
        train(spec, run.root, progress=False, tracker=stop_after(3))
    before = sorted(p.name for p in run.resume_dir.iterdir())
    assert restore(tmp_path / "progress", tmp_path / "w") == []
    assert sorted(p.name for p in run.resume_dir.iterdir()) == before


def test_bad_folders_are_named(tmp_path):
    with pytest.raises(ValueError, match="--from: .* holds no trainings"):
        save(tmp_path / "nowhere", tmp_path / "progress")
    with pytest.raises(ValueError, match="--from: .* is not a progress folder"):
        restore(tmp_path / "nowhere", tmp_path / "w")
