"""A tiny budget on an easy setting must actually learn."""

import numpy as np
import polars as pl
import pytest

from softarm.envs.core import ArmBatch
from softarm.evaluation.trained import load_policy
from softarm.rl.train import resolve_spec, train
from softarm.tracking import Tracker
from tests.rl.rl_helpers import needs_native_bf16, write_config

# A target 0.2 m from the rest tip, a short horizon: reachable within a few updates.
EASY = {"task": {"target": [0.95, 0.15, 0.1], "horizon": 200}}


def final_tip_distance(policy, n: int, steps: int = 200) -> float:
    env = ArmBatch(n, 8, config=policy.env_config, autoreset=False)
    state = env.reset()
    for _ in range(steps):
        state = env.step(policy.act(state, None)).state
    return float(np.linalg.norm(state[:, 3 * n - 3 : 3 * n] - np.asarray(policy.env_config.task.target), axis=1).mean())


@pytest.mark.parametrize("precision", ["fp32", pytest.param("bf16", marks=needs_native_bf16)])
@pytest.mark.parametrize("arch", ["ppo", "mappo"])
def test_tiny_budget_improves_return(tmp_path, arch, precision):
    config = write_config(
        tmp_path / "c.yaml",
        env=EASY,
        train={"precision": precision},
        budget={"updates": 30, "rollout_steps": 1024, "num_arms": 16, "checkpoint_every": 30},
    )
    out = tmp_path / arch
    train(resolve_spec(arch, 2, 0, "smoke", config), out, progress=False, tracker=Tracker(attempts=1))
    returns = pl.read_parquet(out / "metrics.parquet")["mean_return"].drop_nans().to_numpy()
    assert len(returns) >= 6
    assert returns[-3:].mean() > returns[:3].mean() + 0.1
    policy = load_policy(out / "checkpoints" / "update_00030.pt", deterministic=True)
    start = ArmBatch(2, 1, config=policy.env_config).rest_tip_distance
    # An untrained actor outputs ~0 force (output gain 0.01), leaving the tip at the start distance.
    assert final_tip_distance(policy, 2) < 0.7 * start
