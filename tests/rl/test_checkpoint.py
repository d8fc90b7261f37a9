import os
import pickle
import signal
from pathlib import Path

import pytest
import torch

from softarm.atomic import atomic_write
from softarm.evaluation.trained import load_policy
from softarm.rl.checkpoint import FORMAT, CheckpointError, canonical, load_checkpoint
from tests.rl.rl_helpers import flip_tensor_bytes, write_config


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


def test_a_flipped_byte_in_a_tensor_fails_the_checksum(trained, tmp_path):
    bad = tmp_path / "update_00002.pt"
    bad.write_bytes(trained["ppo"].read_bytes())
    flip_tensor_bytes(bad)
    torch.load(bad, weights_only=True)  # PyTorch itself reads it without complaint
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(bad)
    assert str(err.value) == f"checkpoint {bad} is corrupted: its contents do not match the checksum written with it"
    with pytest.raises(CheckpointError, match="do not match the checksum"):
        load_policy(bad)


def test_the_checksum_covers_the_contents_and_is_not_returned(trained):
    from softarm.rl.checkpoint import CHECKSUM, content_checksum

    stored = torch.load(trained["ppo"], weights_only=True)
    checksum = stored.pop(CHECKSUM)
    assert checksum.startswith("sha256:") and checksum == content_checksum(stored)
    loaded = load_checkpoint(trained["ppo"])
    assert CHECKSUM not in loaded and content_checksum(loaded) == checksum
    weights = next(iter(stored["model"].values()))
    weights.view(-1)[0] += 1
    assert content_checksum(stored) != checksum


def save_as_earlier_code(path, payload):
    """How checkpoints were written before they held a checksum (a run in flight has such files)."""
    atomic_write(Path(path), lambda f: torch.save(canonical({"format": FORMAT, **payload}), f))


def test_checkpoints_without_a_checksum_load_and_resume_bit_identically(tmp_path, monkeypatch, capsys):
    import softarm.rl.train as training
    from softarm.rl.checkpoint import CHECKSUM
    from softarm.rl.train import TrainingInterrupted, resolve_spec, train
    from softarm.tracking import Tracker

    class Offline(Tracker):
        def __init__(self, stop_at=None) -> None:
            super().__init__()
            self.enabled, self.stop_at = False, stop_at

        def log_metrics(self, metrics, step) -> None:
            if step == self.stop_at:
                os.kill(os.getpid(), signal.SIGTERM)

    config = write_config(
        tmp_path / "c.yaml", budget={"updates": 5, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 2}
    )
    spec = resolve_spec("ppo", 2, 0, "smoke", config)
    train(spec, tmp_path / "reference", progress=False, tracker=Offline())
    with monkeypatch.context() as patch:  # the first attempt, by the earlier code, stopped after update 3
        patch.setattr(training, "save_checkpoint", save_as_earlier_code)
        with pytest.raises(TrainingInterrupted):
            train(spec, tmp_path / "run", progress=False, tracker=Offline(stop_at=3))
    earlier = [tmp_path / "run/checkpoints/update_00002.pt", tmp_path / "run/resume/update_00003.pt"]
    assert all(CHECKSUM not in torch.load(path, weights_only=True) for path in earlier)
    assert load_checkpoint(earlier[1])["update"] == 3
    capsys.readouterr()
    train(spec, tmp_path / "run", progress=False, tracker=Offline())
    assert "skipping" not in capsys.readouterr().err  # resumed from update 3, the file without a checksum
    for name in ("checkpoints/update_00004.pt", "checkpoints/update_00005.pt"):
        assert (tmp_path / "run" / name).read_bytes() == (tmp_path / "reference" / name).read_bytes()
