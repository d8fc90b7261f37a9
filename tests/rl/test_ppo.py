"""The clipped-surrogate update (softarm.rl.ppo): clipping, one ratio per head, the actor's and
the critic's gradients clipped apart."""

import dataclasses

import pytest
import torch

from softarm.config import ARCHS
from softarm.envs.observations import state_dim
from softarm.rl.distribution import gaussian_log_prob
from softarm.rl.hparams import Hyperparams
from softarm.rl.networks import build_agent
from softarm.rl.ppo import Batch, make_optimizer, ppo_update

SAMPLES = 64
# One epoch of one minibatch, no advantage normalisation (it would give some samples a negative
# advantage) and no entropy bonus: the policy loss alone moves the actor.
HP = dataclasses.replace(Hyperparams(), norm_adv=False, ent_coef=0.0, epochs=1, minibatch_size=SAMPLES)


def _batch(agent, n: int, log_ratio: torch.Tensor, returns: float = 0.0, advantage: float = 1.0) -> Batch:
    """Samples whose ratio pi_new / pi_old is exp(log_ratio) [H] per head, one advantage everywhere."""
    g = torch.Generator().manual_seed(0)
    obs = torch.randn(SAMPLES, state_dim(n), generator=g)
    with torch.no_grad():
        mean = agent.mean(obs)
        u = mean + torch.exp(agent.log_std) * torch.randn(mean.shape, generator=g)
        log_prob = gaussian_log_prob(u, mean, agent.log_std)
    heads = mean.shape[-2]
    return Batch(
        obs=obs,
        u=u,
        log_prob=log_prob - log_ratio,
        advantage=torch.full((SAMPLES, heads), advantage),
        returns=torch.full((SAMPLES, heads), returns),
        value=torch.zeros(SAMPLES, heads),
    )


def _update(agent, batch, optimizer=None):
    before = {k: v.detach().clone() for k, v in agent.named_parameters()}
    stats = ppo_update(agent, optimizer or make_optimizer(agent, HP), batch, HP, torch.Generator().manual_seed(1))
    changed = {k: not torch.equal(before[k], v.detach()) for k, v in agent.named_parameters()}
    return stats, before, changed


@pytest.mark.parametrize("arch", ARCHS)
def test_a_ratio_past_the_clip_with_positive_advantage_moves_no_actor_parameter(arch):
    torch.manual_seed(0)
    agent = build_agent(arch, 2, HP)
    heads = agent.heads
    stats, _, changed = _update(agent, _batch(agent, 2, torch.full((heads,), 1.0), returns=1.0))
    assert stats.clip_fraction == 1.0
    assert not any(changed[k] for k, _ in agent.named_parameters() if not k.startswith("critic."))
    assert all(changed[k] for k, _ in agent.named_parameters() if k.startswith("critic."))
    # Inside the clip range the same advantages move every actor parameter.
    agent = build_agent(arch, 2, HP)
    stats, _, changed = _update(agent, _batch(agent, 2, torch.zeros(heads)))
    assert stats.clip_fraction == 0.0 and all(changed.values())


def test_each_mappo_head_has_its_own_ratio():
    """Agent 0's ratio is past the clip, agent 1's is not: only agent 1's actor and log-std move
    (the shared encoder and aggregator move through agent 1's loss)."""
    torch.manual_seed(0)
    n = 3
    agent = build_agent("mappo", n, HP)
    before_w = [layer.weight.detach().clone() for layer in agent.actor if hasattr(layer, "weight")]
    before_std = agent.log_std.detach().clone()
    stats, _, changed = _update(agent, _batch(agent, n, torch.tensor([1.0, 0.0, 0.0])))
    assert stats.clip_fraction == pytest.approx(1 / 3)
    after_w = [layer.weight.detach() for layer in agent.actor if hasattr(layer, "weight")]
    for old, new in zip(before_w, after_w):
        assert torch.equal(old[0], new[0]) and not torch.equal(old[1], new[1]) and not torch.equal(old[2], new[2])
    assert torch.equal(before_std[0], agent.log_std.detach()[0])
    assert not torch.equal(before_std[1], agent.log_std.detach()[1])
    assert changed["encoder.0.weight"] and changed["aggregator.0.weight"]


def test_actor_and_critic_gradients_are_clipped_apart():
    """A huge value loss makes the critic's gradient norm huge; clipped on its own, it is cut to
    max_grad_norm without shrinking the actor's step (plain SGD, lr 1: step = -clipped gradient)."""
    torch.manual_seed(0)
    agent = build_agent("ppo", 2, HP)
    batch = _batch(agent, 2, torch.zeros(1), returns=1e4, advantage=0.01)
    reference = build_agent("ppo", 2, HP)
    reference.load_state_dict(agent.state_dict())
    obs = batch.obs
    log_prob = gaussian_log_prob(batch.u, reference.mean(obs), reference.log_std)
    policy_loss = -(torch.exp(log_prob - batch.log_prob) * batch.advantage).mean()
    actor_grads = torch.autograd.grad(policy_loss, reference.actor_parameters())
    actor_norm = torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for g in actor_grads]))
    assert actor_norm < HP.max_grad_norm  # so that clipping the two together would have shrunk it

    sgd = torch.optim.SGD(agent.parameters(), lr=1.0)
    _, before, _ = _update(agent, batch, sgd)
    critic_step = torch.linalg.vector_norm(
        torch.stack(
            [
                torch.linalg.vector_norm(before[k] - v.detach())
                for k, v in agent.named_parameters()
                if k.startswith("critic.")
            ]
        )
    )
    assert critic_step == pytest.approx(HP.max_grad_norm, rel=1e-4)
    name_of = {id(v): k for k, v in agent.named_parameters()}
    for param, grad in zip(agent.actor_parameters(), actor_grads):
        torch.testing.assert_close(before[name_of[id(param)]] - param.detach(), grad, rtol=1e-4, atol=1e-7)
