"""The exploration remedies as train options: a bounded log-std, the per-dimension and the
squashed entropy bonus (docs/interpretation.md)."""

import math

import pytest
import torch

from softarm.rl.distribution import entropy_bonus, policy_log_std
from softarm.rl.hparams import Hyperparams
from softarm.rl.networks import build_agent


def gaussian_entropy(log_std):
    return (log_std + 0.5 * (1.0 + math.log(2 * math.pi))).sum(dim=-1).mean()


@pytest.mark.parametrize("arch", ["ppo", "mappo"])
def test_the_policy_acts_with_the_clamped_log_std(arch):
    agent = build_agent(arch, 2, Hyperparams(log_std_min=-1.0, log_std_max=0.0))
    with torch.no_grad():
        agent.log_std.copy_(torch.linspace(-3.0, 3.0, agent.log_std.numel()).reshape(agent.log_std.shape))
    bounded = policy_log_std(agent)
    assert bounded.min() == -1.0 and bounded.max() == 0.0
    gaussian_entropy(bounded).backward()
    inside = (agent.log_std > -1.0) & (agent.log_std < 0.0)
    assert torch.equal(agent.log_std.grad != 0, inside)  # no gradient pushes it past a bound
    unbounded = build_agent(arch, 2, Hyperparams())
    assert policy_log_std(unbounded) is unbounded.log_std


def test_per_dimension_bonus_is_the_entropy_over_the_head_width():
    log_std = torch.full((1, 24), 0.3)
    entropy = gaussian_entropy(log_std)
    assert entropy_bonus(entropy, torch.zeros(5, 1, 24), log_std, "per_dim", torch.Generator()) == entropy / 24
    assert entropy_bonus(entropy, torch.zeros(5, 1, 24), log_std, "gaussian", torch.Generator()) is entropy


def test_squashed_bonus_falls_as_the_means_saturate_and_reaches_them():
    log_std = torch.full((2, 3), -2.0)
    entropy = gaussian_entropy(log_std)
    centred = torch.zeros(4000, 2, 3, requires_grad=True)
    saturated = torch.full((4000, 2, 3), 4.0, requires_grad=True)
    at_zero = entropy_bonus(entropy, centred, log_std, "squashed", torch.Generator().manual_seed(0))
    at_four = entropy_bonus(entropy, saturated, log_std, "squashed", torch.Generator().manual_seed(0))
    # log(1 - tanh(u)^2) is about 0 near u = 0 and about 2 log 2 - 2|u| far out, per dimension.
    assert at_zero.item() == pytest.approx(entropy.item(), abs=0.1)
    assert at_four.item() == pytest.approx(entropy.item() + 3 * (2 * math.log(2) - 8), abs=0.1)
    at_four.backward()
    assert (saturated.grad < 0).all()  # the bonus pulls saturated means back


def test_bad_values_are_named():
    with pytest.raises(ValueError, match="train.entropy must be one of gaussian, per_dim, squashed"):
        Hyperparams(entropy="tanh")
    with pytest.raises(ValueError, match=r"train.log_std_min \(1.0\) must be below train.log_std_max \(0.0\)"):
        Hyperparams(log_std_min=1.0, log_std_max=0.0)


@pytest.mark.parametrize("arch", ["ppo", "mappo"])
def test_a_training_with_the_remedies_runs_and_keeps_its_bound(tmp_path, arch):
    from softarm.evaluation.trained import load_policy
    from softarm.rl.train import resolve_spec, train
    from softarm.tracking import Tracker
    from tests.rl.rl_helpers import write_config

    budget = {"updates": 3, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 3}
    options = {"entropy": "squashed", "ent_coef": 5.0, "log_std_max": -0.4}
    config = write_config(tmp_path / "c.yaml", budget=budget, train=options)
    train(resolve_spec(arch, 2, 0, "smoke", config), tmp_path / "run", progress=False, tracker=Tracker(attempts=1))
    policy = load_policy(tmp_path / "run" / "checkpoints" / "update_00003.pt")
    assert policy.hparams.entropy == "squashed" and policy_log_std(policy.agent).max() <= -0.4
