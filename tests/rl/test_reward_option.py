"""train.reward and the reward variants of the grid: what each learner's heads are trained on, the
paper's rewards unchanged under the default, and checkpoints from before the option resumed."""

import numpy as np
import pytest
import torch

from softarm.config import ARCH_VARIANTS, ARCHS, EnvConfig, TaskParams, base_arch
from softarm.configcheck import validate_workflow_config
from softarm.envs.core import ArmBatch
from softarm.envs.observations import state_dim
from softarm.rl.checkpoint import save_checkpoint
from softarm.rl.distribution import squash
from softarm.rl.hparams import REWARDS, Hyperparams, arch_hparams
from softarm.rl.networks import CentralisedPPO, DistributedMAPPO, build_agent
from softarm.rl.resume import same_configuration
from softarm.rl.rollout import RunningNorm, collect_rollout, head_rewards, trains_on_team_reward
from softarm.rl.rundir import RunDir
from softarm.rl.train import Learner, resolve_spec, train
from tests.rl.rl_helpers import write_config

N = 3
TINY = {"updates": 4, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 2}


@pytest.mark.parametrize("bad", ["Paper", "mean", "", 1])
def test_reward_is_validated_by_name(bad):
    with pytest.raises(ValueError, match="^train.reward must be one of paper, team, shaped, got"):
        Hyperparams(reward=bad)


def expected_head_rewards(arch, reward, r, r_i):
    """What the option promises, written out: PPO gets r or mean_i r_i, agent i gets r or r_i."""
    team = reward == "team" or (reward == "paper" and base_arch(arch) == "ppo")
    if base_arch(arch) == "ppo":
        return r[:, None] if team else r_i.mean(axis=1, keepdims=True)
    return np.repeat(r[:, None], N, axis=1) if team else r_i


@pytest.mark.parametrize("reward", REWARDS)
@pytest.mark.parametrize("arch", ["ppo", "mappo", "ippo", "mappo_nomsg"])
def test_each_learner_gets_the_reward_its_setting_names(arch, reward):
    rng = np.random.default_rng(0)
    r, r_i = rng.normal(size=5), rng.normal(size=(5, N))
    agent = build_agent(arch, N, Hyperparams(reward=reward))
    got = head_rewards(r, r_i, agent.heads, trains_on_team_reward(agent, reward))
    np.testing.assert_array_equal(got, expected_head_rewards(arch, reward, r, r_i))


def replayed(arch, reward):
    """A rollout under ``reward`` and a fresh env stepped with its actions: (rollout, step results)."""
    env = EnvConfig(task=TaskParams(horizon=7))  # episode ends (autoresets) inside the rollout
    torch.manual_seed(0)
    agent = build_agent(arch, N, Hyperparams(reward=reward))
    arms = ArmBatch(N, 4, "nominal", env)
    state = arms.reset()
    rollout, _, _ = collect_rollout(
        arms,
        agent,
        RunningNorm(state_dim(N)),
        torch.Generator().manual_seed(0),
        state,
        {"return": np.zeros(4)},
        12,
        reward,
    )
    again = ArmBatch(N, 4, "nominal", env)
    again.reset()
    results = [again.step(squash(u, env.task.f_max).reshape(4, -1).double().numpy()) for u in rollout.u]
    return rollout, results


@pytest.mark.parametrize("arch", ["ppo", "mappo"])
def test_paper_rollout_rewards_are_the_old_ones_bit_for_bit(arch):
    """The rollout's expression before the option: r for PPO's head, r_i for MAPPO's."""
    rollout, results = replayed(arch, "paper")
    for t, result in enumerate(results):
        old = torch.from_numpy(result.reward[:, None] if arch == "ppo" else result.agent_rewards)
        assert torch.equal(rollout.reward[t], old.float())


@pytest.mark.parametrize("arch, reward", [("ppo", "shaped"), ("mappo", "team"), ("ppo", "team"), ("mappo", "shaped")])
def test_rollout_trains_each_head_on_its_settings_reward(arch, reward):
    rollout, results = replayed(arch, reward)
    for t, result in enumerate(results):
        want = expected_head_rewards(arch, reward, result.reward, result.agent_rewards)
        assert torch.equal(rollout.reward[t], torch.from_numpy(want).float())


def test_variants_are_their_base_arch_with_their_reward(tmp_path):
    assert set(ARCH_VARIANTS) <= set(ARCHS)
    for arch, module, reward in (("ppo_shaped", CentralisedPPO, "shaped"), ("mappo_team", DistributedMAPPO, "team")):
        spec = resolve_spec(arch, N, 0, "smoke")
        assert spec.hparams.reward == reward and spec.resolved()["train"]["reward"] == reward
        assert type(build_agent(arch, N, spec.hparams)) is module
    assert resolve_spec("ppo", N, 0, "smoke").hparams.reward == "paper"
    rollout, _, _ = Learner(
        resolve_spec("mappo_team", N, 0, "smoke", write_config(tmp_path / "c.yaml", TINY))
    ).collect()
    assert torch.equal(rollout.reward, rollout.reward[..., :1].expand_as(rollout.reward))


def test_a_variant_refuses_a_config_that_sets_another_reward(tmp_path):
    config = write_config(tmp_path / "c.yaml", train={"reward": "team"})
    with pytest.raises(
        ValueError, match="^train.reward is 'team', but arch ppo_shaped is ppo with train.reward 'shaped'$"
    ):
        resolve_spec("ppo_shaped", N, 0, "smoke", config)
    assert resolve_spec("mappo_team", N, 0, "smoke", config).hparams.reward == "team"
    assert arch_hparams("ppo", Hyperparams(reward="team")).reward == "team"
    workflow = {"budget": "smoke", "grid": {"archs": ["ppo", "ppo_shaped"], "n": [N]}, "train": {"reward": "team"}}
    with pytest.raises(ValueError, match="arch ppo_shaped"):
        validate_workflow_config(workflow)


def test_a_checkpoint_from_before_the_reward_option_resumes_bit_identically(tmp_path, capsys):
    config = write_config(tmp_path / "c.yaml", TINY)
    spec = resolve_spec("mappo", N, 0, "smoke", config)
    wanted = spec.resolved()
    older = {**wanted, "train": {k: v for k, v in wanted["train"].items() if k != "reward"}}
    assert same_configuration(older, wanted)
    assert not same_configuration(older, {**wanted, "train": {**wanted["train"], "reward": "team"}})
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    train(spec, straight, progress=False)
    learner = Learner(spec)
    for _ in range(2):
        learner.step()
    payload = learner.payload()
    payload["config"] = older  # what the code before the option wrote
    save_checkpoint(RunDir(resumed).checkpoint(2), payload)
    train(spec, resumed, progress=False)
    assert "resuming" in capsys.readouterr().err
    final = "checkpoints/update_00004.pt"
    assert (straight / final).read_bytes() == (resumed / final).read_bytes()
