"""``softarm bench profile``: where one learner update spends its time (torch.profiler, one core).

Runs a paper-budget rollout of (arch, n), then profiles ``make_batch`` + ``ppo_update`` on it
(after one unprofiled warm-up update) and lists the operators by self CPU time. The table in
docs/performance.md comes from this command.
"""

from __future__ import annotations

import argparse
import dataclasses

from softarm.config import ARCHS
from softarm.rl.precision import PRECISIONS, cpu_capability


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--arch", default="mappo", choices=ARCHS)
    parser.add_argument("--n", type=int, default=12, help="sections (default 12)")
    parser.add_argument("--precision", default="auto", choices=PRECISIONS)
    parser.add_argument("--top", type=int, default=12, help="operators listed (default 12)")


def run(args: argparse.Namespace) -> dict:
    import torch
    from torch.profiler import ProfilerActivity, profile

    from softarm.rl.ppo import make_batch, ppo_update
    from softarm.rl.train import Learner, resolve_spec

    if args.top < 1:
        raise ValueError(f"--top must be >= 1, got {args.top}")
    torch.set_num_threads(1)
    spec = resolve_spec(args.arch, args.n, 0, "paper")
    spec = dataclasses.replace(spec, hparams=dataclasses.replace(spec.hparams, precision=args.precision))
    learner = Learner(spec)  # learner.hparams: the precision resolved for this CPU
    rollout, _, _ = learner.collect()

    def update() -> None:
        ppo_update(
            learner.agent,
            learner.optimizer,
            make_batch(learner.agent, rollout, learner.hparams),
            learner.hparams,
            learner.generator,
        )

    update()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        update()
    events = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in events)
    rows = [
        {
            "op": e.key,
            "calls": e.count,
            "self_ms": round(e.self_cpu_time_total / 1e3, 1),
            "share_%": round(100 * e.self_cpu_time_total / total, 1),
        }
        for e in events[: args.top]
    ]
    return {
        "table": rows,
        "arch": args.arch,
        "n": args.n,
        "precision": learner.hparams.precision,
        "cpu_capability": cpu_capability(),
        "update_self_ms": round(total / 1e3, 1),
        "samples": rollout.obs.shape[0] * rollout.obs.shape[1],
    }
