"""Training on the task family: targets and starts from the training's own stream, in the checkpoint,
so a resumed run is bit for bit the uninterrupted one."""

import os
import signal

import numpy as np
import pytest

from softarm.envs.task import TRAINING, episode_draws, sample_tasks
from softarm.rl.checkpoint import load_checkpoint
from softarm.rl.train import Learner, TrainingInterrupted, resolve_spec, train
from tests.rl.rl_helpers import write_config
from tests.rl.test_resume import Offline, assert_same_state

TINY = {"updates": 4, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 2}
FAMILY = {"task": {"target_mode": "sampled", "start": "perturbed", "success": "hold", "hold_steps": 3, "horizon": 12}}


@pytest.fixture
def spec(tmp_path):
    return resolve_spec("ppo", 2, 5, "smoke", write_config(tmp_path / "c.yaml", budget=TINY, env=FAMILY))


def test_training_targets_come_from_the_training_stream(spec):
    learner = Learner(spec)
    first = sample_tasks(spec.env, 2, "nominal", episode_draws(5, np.arange(4), TRAINING))
    np.testing.assert_array_equal(learner.state[:, -3:], first.target)
    learner.step()  # 16 steps per arm, horizon 12: every arm has started another episode
    assert learner.env.task_stream.count >= 8
    env = learner.payload()["env"]
    assert int(env["task.count"][0]) == learner.env.task_stream.count
    assert {"task.target", "task.inside", "task.start_theta"} <= env.keys()


def test_a_resumed_run_on_the_family_is_bit_identical(spec, tmp_path):
    reference = tmp_path / "reference"
    train(spec, reference, progress=False, tracker=Offline())

    def terminate(step):
        if step == 3:
            os.kill(os.getpid(), signal.SIGTERM)

    out = tmp_path / "run"
    with pytest.raises(TrainingInterrupted):
        train(spec, out, progress=False, tracker=Offline(terminate))
    train(spec, out, progress=False, tracker=Offline())
    final = "checkpoints/update_00004.pt"
    assert (out / final).read_bytes() == (reference / final).read_bytes()
    assert_same_state(load_checkpoint(out / final), load_checkpoint(reference / final))
