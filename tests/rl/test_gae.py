import torch

from softarm.rl.rollout import gae


def test_gae_hand_computed_truncation_vs_termination():
    # Arm 0 is truncated after step 1 (bootstrap V(final state) = 4), arm 1 terminates there (no bootstrap).
    reward = torch.tensor([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]).unsqueeze(-1)
    value = torch.tensor([[0.5, 0.5], [1.0, 1.0], [1.5, 1.5]]).unsqueeze(-1)
    next_value = torch.tensor([[1.0, 1.0], [4.0, 4.0], [2.0, 2.0]]).unsqueeze(-1)
    terminated = torch.tensor([[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    done = torch.tensor([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]])
    adv, returns = gae(reward, value, next_value, terminated, done, gamma=0.5, lam=0.5)
    # delta = r + gamma (1 - term) V' - V;  A_t = delta_t + gamma lam (1 - done_t) A_{t+1}
    expected = torch.tensor([[1.75, 1.25], [3.0, 1.0], [2.5, 2.5]]).unsqueeze(-1)
    torch.testing.assert_close(adv, expected)
    torch.testing.assert_close(returns, expected + value)


def test_gae_heads_are_independent():
    torch.manual_seed(0)
    reward, value, next_value = torch.randn(3, 5, 4, 2).unbind(0)
    terminated = (torch.rand(5, 4) < 0.2).float()
    done = torch.maximum(terminated, (torch.rand(5, 4) < 0.2).float())
    adv, _ = gae(reward, value, next_value, terminated, done, 0.99, 0.95)
    for h in range(2):
        single, _ = gae(
            reward[..., h : h + 1], value[..., h : h + 1], next_value[..., h : h + 1], terminated, done, 0.99, 0.95
        )
        torch.testing.assert_close(adv[..., h : h + 1], single)
