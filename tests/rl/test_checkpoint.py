import os
import pickle

import numpy as np
import pytest
import torch

from softarm.rl.checkpoint import CheckpointError, load_checkpoint, load_policy
from softarm.rl.train import resolve_spec, train

from tests.rl.rl_helpers import write_config


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    config = write_config(out / "config.yaml", budget={"updates": 2, "rollout_steps": 64, "num_arms": 4,
                                                       "checkpoint_every": 1})
    paths = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{out / 'mlflow.db'}")
        for arch in ("ppo", "mappo"):
            train(resolve_spec(arch, 3, 0, "smoke", config), out / arch, progress=False)
            paths[arch] = out / arch / "checkpoints" / "update_00002.pt"
    return paths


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


def test_policy_loader_uses_actor_only(trained):
    for arch, path in trained.items():
        policy = load_policy(path, deterministic=True)
        assert (policy.arch, policy.n_sections, policy.update) == (arch, 3, 2)
        assert policy.agent.critic is None
        assert policy.env_config.task.f_max == 15.0
        state = np.random.default_rng(0).normal(size=(5, 21))
        a = policy.act(state)
        assert a.shape == (5, 9) and np.all(np.abs(a) <= 15.0)
        np.testing.assert_array_equal(a, policy.act(state))
        stochastic = load_policy(path)
        a1 = stochastic.act(state, torch.Generator().manual_seed(3))
        a2 = stochastic.act(state, torch.Generator().manual_seed(3))
        np.testing.assert_array_equal(a1, a2)
        assert not np.allclose(a1, a)


def test_policy_loader_checks_expected_arch_and_n(trained):
    assert load_policy(trained["ppo"], arch="ppo", n_sections=3).arch == "ppo"
    with pytest.raises(ValueError, match="expected mappo"):
        load_policy(trained["ppo"], arch="mappo")
    with pytest.raises(ValueError, match="expected n=8"):
        load_policy(trained["mappo"], n_sections=8)


def test_policy_rejects_wrong_state_width(trained):
    with pytest.raises(ValueError, match="shape"):
        load_policy(trained["mappo"]).act(np.zeros((2, 15)))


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
