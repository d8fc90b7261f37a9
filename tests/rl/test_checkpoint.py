import os
import pickle
from pathlib import Path

import pytest
import torch

from softarm.evaluation.trained import load_policy
from softarm.rl.checkpoint import CheckpointError, load_checkpoint


def test_checkpoints_load_with_weights_only(trained):
    for arch, path in trained.items():
        payload = torch.load(path, weights_only=True)
        assert payload["arch"] == arch and payload["update"] == 2 and payload["n_sections"] == 3
        assert {"model", "optimizer", "normalizer", "rng", "env", "config"} <= set(payload)
        assert payload["env"]["t"].shape == (4,)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty"])
def test_damaged_checkpoint_gives_one_line_error(trained, tmp_path, damage):
    data = trained["ppo"].read_bytes()
    bad = tmp_path / "update_00002.pt"
    bad.write_bytes({"truncate": data[: len(data) // 2], "garbage": b"\x80\x02not a checkpoint", "empty": b""}[damage])
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(bad)
    message = str(err.value)
    assert str(bad) in message and "\n" not in message and "corrupted, truncated" in message


class Payload:
    """Unpickling this runs ``touch MARKER``: what a malicious checkpoint does to an unsafe loader."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.parametrize("how", ["torch.save", "pickle protocol 2", "pickle protocol 4"])
def test_malicious_checkpoint_is_refused_without_running_it_or_advising_the_unsafe_load(tmp_path, how):
    marker, path = tmp_path / "pwned", tmp_path / "update_00002.pt"
    if how == "torch.save":
        torch.save({"format": "softarm-rl-checkpoint/1", "model": Payload(marker)}, path)
    else:
        path.write_bytes(pickle.dumps(Payload(marker), protocol=int(how[-1])))
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(path)
    message = str(err.value)
    assert not marker.exists()
    assert str(path) in message and "\n" not in message and "weights_only" not in message
    assert "posix.system" in message or "Unsupported operand" in message  # PyTorch's reason is kept
    with pytest.raises(CheckpointError, match="posix.system|Unsupported operand"):
        load_policy(path)


def test_truncated_checkpoint_names_the_damage(trained, tmp_path):
    bad = tmp_path / "update_00002.pt"
    bad.write_bytes(trained["ppo"].read_bytes()[:1000])
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(bad)
    message = str(err.value)
    assert "failed reading zip archive" in message and "\n" not in message and len(message) < 400


def test_checkpoint_writes_do_not_follow_a_link_out_of_the_working_directory(tmp_path, monkeypatch):
    from softarm.atomic import OutsideWorkingDirectory
    from softarm.rl.checkpoint import link_checkpoint, save_checkpoint

    (tmp_path / "work/run").mkdir(parents=True)
    (tmp_path / "outside").mkdir()
    (tmp_path / "work/run/resume").symlink_to(tmp_path / "outside", target_is_directory=True)
    monkeypatch.chdir(tmp_path / "work")
    save_checkpoint(Path("run/checkpoints/update_00001.pt"), {"update": 1})
    for write in (
        lambda: save_checkpoint(Path("run/resume/update_00001.pt"), {"update": 1}),
        lambda: link_checkpoint(Path("run/checkpoints/update_00001.pt"), Path("run/resume/update_00001.pt")),
    ):
        with pytest.raises(OutsideWorkingDirectory, match="run/resume is a symbolic link out of the working"):
            write()
    assert list((tmp_path / "outside").iterdir()) == []
