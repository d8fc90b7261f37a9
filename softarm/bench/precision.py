"""``softarm bench precision --checkpoint PATH``: what bf16 autocast changes in each tensor of an update.

Resumes the run of a training checkpoint, collects one rollout of its own policy, and computes
the update's inputs twice, in fp32 and under bf16 autocast: values V(s), GAE advantages, the
actor's means and the log-probabilities of the actions taken. Each row gives the mean and the
largest absolute difference, beside the scale it should be compared with. The decisions in
docs/interpretation.md ("Precision") are read from this table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", type=Path, required=True, help="a training checkpoint (update_*.pt)")


def run(args: argparse.Namespace) -> dict:
    import torch

    from softarm.budgets import TrainBudget
    from softarm.config import EnvConfig, from_mapping
    from softarm.rl.checkpoint import load_checkpoint
    from softarm.rl.distribution import gaussian_log_prob, policy_log_std
    from softarm.rl.hparams import Hyperparams
    from softarm.rl.precision import forward_precision
    from softarm.rl.rollout import gae
    from softarm.rl.train import Learner, RunSpec

    torch.set_num_threads(1)
    payload = load_checkpoint(args.checkpoint)
    config = payload["config"]
    spec = RunSpec(
        config["arch"],
        config["n"],
        config["seed"],
        config["budget_name"],
        from_mapping(TrainBudget, config["budget"], prefix="budget"),
        from_mapping(Hyperparams, config["train"], prefix="train"),
        from_mapping(EnvConfig, config["env"], prefix="env"),
    )
    learner = Learner(spec)
    learner.load(payload)
    rollout, _, _ = learner.collect()
    hp, agent = spec.hparams, learner.agent
    tensors = {}
    with torch.no_grad():
        for precision in ("fp32", "bf16"):
            with forward_precision(precision):
                value = agent.value(rollout.obs).float()
                next_value = agent.value(rollout.final_obs).float()
                mean = agent.mean(rollout.obs).float()
            advantage, _ = gae(
                rollout.reward, value, next_value, rollout.terminated, rollout.done, hp.gamma, hp.gae_lambda
            )
            tensors[precision] = {
                "value": value,
                "advantage": advantage,
                "mean": mean,
                "log_prob": gaussian_log_prob(rollout.u, mean, policy_log_std(agent)),
            }
    scales = {
        "value": ("sd of V", tensors["fp32"]["value"].std()),
        "advantage": ("sd of advantages", tensors["fp32"]["advantage"].std()),
        "mean": ("policy sigma", torch.exp(policy_log_std(agent).detach()).mean()),
        "log_prob": ("PPO clip (ratio)", torch.tensor(hp.clip)),
    }
    rows = []
    for name, (scale_name, scale) in scales.items():
        diff = (tensors["bf16"][name] - tensors["fp32"][name]).abs()
        rows.append(
            {
                "tensor": name,
                "mean_abs_diff": f"{float(diff.mean()):.2e}",
                "max_abs_diff": f"{float(diff.max()):.2e}",
                "compare_with": scale_name,
                "scale": f"{float(scale):.3g}",
                "mean_diff_over_scale": f"{float(diff.mean() / scale):.3f}",
            }
        )
    a32, a16 = (tensors[p]["advantage"].flatten().numpy() for p in ("fp32", "bf16"))
    return {
        "table": rows,
        "checkpoint": str(args.checkpoint),
        "arch": spec.arch,
        "n": spec.n,
        "update": int(payload["update"]),
        "advantage_correlation": round(float(np.corrcoef(a32, a16)[0, 1]), 5),
    }
