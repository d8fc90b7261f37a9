"""``softarm bench train``: the learner's old path (fp32) against the new one, and the paper-budget projection.

Each (arch, n) runs real updates of :class:`softarm.rl.train.Learner` (rollout of the budget's
arms, GAE, 5 epochs of the clipped update) on one core with torch threads = 1, once with
``precision=fp32`` (the old path) and once with the new path's precision (``--precision``,
default bf16), their updates interleaved so a load change on a shared machine hits both
alike. ``speedup`` is the ratio of learner samples/s (the update, not the rollout, which runs
in fp32 in both). The new path's seconds per update, interpolated linearly in n over the
grid, times the paper budget's updates, summed over all (arch, n) trainings and divided by
the cores, give ``projected_paper_hours`` (training only; ``softarm bench workflow`` adds the
evaluations and schedules the jobs).

``--compile`` measures instead, per (arch, n) and precision, the eager learner against one
whose ``agent.mean`` and ``agent.value`` are ``torch.compile``'d (inductor; what make_batch,
ppo_update and collect_rollout call, so the algorithm and its arithmetic stay the same and
Learner is not touched): seconds per update (make_batch + ppo_update), seconds of the
rollout's 32-row actor forwards per update, their ratios, and the compile warm-up.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from softarm.bench import MACHINE_CORES, pinned_core
from softarm.budgets import resolve_preset
from softarm.config import PAPER_ARCHS
from softarm.configfile import load_config
from softarm.rl.precision import PRECISIONS, cpu_capability, resolve_precision

GRID_N = (2, 3, 4, 6, 8, 12)
OLD_PATH = "fp32"
COMPILE_MODES = ("default", "max-autotune-no-cudagraphs")
COMPILE_WARMUP_UPDATES = 1
"""Untimed updates of each path before the timed ones (the compiled path's compiles its graphs)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, nargs="+", default=[2, 8, 12], help="sections to measure")
    parser.add_argument("--updates", type=int, default=4, help="timed updates per (arch, n, path), after one warm-up")
    parser.add_argument(
        "--precision",
        default="auto",
        choices=PRECISIONS,
        help="the new path's train.precision (auto: bf16 where this CPU has native bf16, else fp32 alone)",
    )
    parser.add_argument("--config", default=None, help="config.yaml (budgets.paper.train, train)")
    parser.add_argument("--cores", type=int, default=os.cpu_count() or 1, help="cores for the projection")
    parser.add_argument(
        "--compile",
        action="store_true",
        help="eager against torch.compile'd (inductor) forward passes, per (arch, n) and precision, instead",
    )
    parser.add_argument(
        "--archs",
        nargs="+",
        default=list(PAPER_ARCHS),
        choices=PAPER_ARCHS,
        help="architectures of --compile (the projection needs them all)",
    )
    parser.add_argument(
        "--compile-mode",
        default="default",
        choices=COMPILE_MODES,
        help="torch.compile mode of --compile (default: default)",
    )


def _paper_learner(arch: str, n: int, config: dict, precision: str):
    """A :class:`softarm.rl.train.Learner` of the paper budget (with the config's overrides) at ``precision``."""
    from softarm.rl.train import Learner, resolve_spec

    spec = resolve_spec(arch, n, 0, "paper")
    spec = dataclasses.replace(spec, budget=resolve_preset(config, "paper").train)
    return Learner(dataclasses.replace(spec, hparams=dataclasses.replace(spec.hparams, precision=precision)))


def measure(arch: str, n: int, updates: int, config: dict, precision: str) -> dict:
    """Median rates of ``updates`` paper-budget updates of (arch, n) on each path, after one warm-up each."""
    if updates < 1:
        raise ValueError(f"--updates must be >= 1, got {updates}")
    learners = {p: _paper_learner(arch, n, config, p) for p in dict.fromkeys((OLD_PATH, precision))}
    for learner in learners.values():
        learner.step()
    metrics: dict[str, list[dict]] = {p: [] for p in learners}
    seconds: dict[str, list[float]] = {p: [] for p in learners}
    for _ in range(updates):
        for p, learner in learners.items():
            start = time.perf_counter()
            metrics[p].append(learner.step())
            seconds[p].append(time.perf_counter() - start)
    median = {
        p: {k: float(np.median([m[k] for m in ms])) for k in ("env_steps_per_s", "samples_per_s")}
        for p, ms in metrics.items()
    }
    new = median[precision]
    s_new = float(np.median(seconds[precision]))
    return {
        "arch": arch,
        "n": n,
        "env_steps_per_s": round(new["env_steps_per_s"]),
        "samples_per_s_fp32": round(median[OLD_PATH]["samples_per_s"]),
        f"samples_per_s_{precision}": round(new["samples_per_s"]),
        "speedup": round(new["samples_per_s"] / median[OLD_PATH]["samples_per_s"], 2),
        "s_per_update_fp32": round(float(np.median(seconds[OLD_PATH])), 4),
        f"s_per_update_{precision}": round(s_new, 4),
        "paper_hours_one_core": round(s_new * learners[precision].spec.budget.updates / 3600, 2),
    }


class _Forward:
    """Stands in for ``agent.mean`` or ``agent.value`` on one path of ``--compile``.

    ``compiled`` (None on the eager path) takes the calls of a fixed shape: the rollout's
    (``rows`` arms), make_batch's ([T, rows, *]) and ppo_update's (``samples`` = T * rows), each
    its own static-shape graph; the bootstrap values of the episode ends (a varying number of
    rows, a small share of one forward) stay eager. ``seconds`` adds up the rollout's calls.
    """

    def __init__(self, method, compiled, rows: int, samples: int) -> None:
        self.method, self.compiled, self.rows, self.samples = method, compiled, rows, samples
        self.seconds = 0.0

    def __call__(self, s):
        fixed = s.dim() != 2 or s.shape[0] in (self.rows, self.samples)
        forward = self.compiled if fixed and self.compiled is not None else self.method
        if s.dim() != 2 or s.shape[0] != self.rows:
            return forward(s)
        start = time.perf_counter()
        out = forward(s)
        self.seconds += time.perf_counter() - start
        return out


def measure_compile(arch: str, n: int, updates: int, config: dict, precision: str, mode: str) -> dict:
    """Median seconds per paper-budget update of (arch, n) at ``precision``, eager and with
    ``agent.mean``/``agent.value`` compiled (:class:`_Forward`), their updates interleaved, after
    :data:`COMPILE_WARMUP_UPDATES` each; the same for the rollout's actor forwards (fp32 in both,
    whatever ``precision``), and the compiled forwards' largest deviation from the eager ones."""
    import torch
    from torch._dynamo.utils import counters

    if updates < 1:
        raise ValueError(f"--updates must be >= 1, got {updates}")
    torch._dynamo.reset()  # each (arch, n, precision) compiles from scratch, within the recompile limit
    paths = {p: _paper_learner(arch, n, config, precision) for p in ("eager", "compiled")}
    budget = paths["eager"].spec.budget
    rows, samples = budget.num_arms, budget.num_arms * budget.steps_per_arm
    timers = {}
    for p, learner in paths.items():
        for name in ("value", "mean"):  # timers[p] ends up the mean's, whose rollout calls count
            method = getattr(learner.agent, name)
            compiled = None if p == "eager" else torch.compile(method, backend="inductor", mode=mode, dynamic=False)
            timers[p] = _Forward(method, compiled, rows, samples)
            setattr(learner.agent, name, timers[p])

    # The same weights (Learner seeds torch): the deviation on the first rollout's first state,
    # before the learners part (the compiled arithmetic rounds differently). Compiling starts here.
    x = paths["eager"].norm(paths["eager"].state)
    warmup, out = {}, {}
    for p, learner in paths.items():
        start = time.perf_counter()
        with torch.no_grad():
            out[p] = learner.agent.mean(x), learner.agent.value(x)
        warmup[p] = time.perf_counter() - start
    deviation = [float((c - e).abs().max()) for c, e in zip(out["compiled"], out["eager"], strict=True)]
    for _ in range(COMPILE_WARMUP_UPDATES):
        for p, learner in paths.items():
            start = time.perf_counter()
            learner.step()
            warmup[p] += time.perf_counter() - start
    graphs = counters["stats"]["unique_graphs"]
    update_s: dict[str, list[float]] = {p: [] for p in paths}
    actor_s: dict[str, list[float]] = {p: [] for p in paths}
    for _ in range(updates):
        for p, learner in paths.items():
            timers[p].seconds = 0.0
            metrics = learner.step()
            update_s[p].append(samples / metrics["samples_per_s"])
            actor_s[p].append(timers[p].seconds)
    graphs = counters["stats"]["unique_graphs"] - graphs
    median = {p: (float(np.median(update_s[p])), float(np.median(actor_s[p]))) for p in paths}
    (u_eager, a_eager), (u_compiled, a_compiled) = median["eager"], median["compiled"]
    return {
        "arch": arch,
        "n": n,
        "precision": precision,
        "s_per_update_eager": round(u_eager, 4),
        "s_per_update_compiled": round(u_compiled, 4),
        "update_speedup": round(u_eager / u_compiled, 3),
        "s_actor_per_rollout_eager": round(a_eager, 4),
        "s_actor_per_rollout_compiled": round(a_compiled, 4),
        "actor_speedup": round(a_eager / a_compiled, 3),
        "compile_warmup_s": round(warmup["compiled"] - warmup["eager"], 1),
        "mean_max_abs_diff": deviation[0],
        "value_max_abs_diff": deviation[1],
        "graphs_compiled_while_timed": graphs,
    }


def run_compile(args: argparse.Namespace) -> dict:
    """``--compile``: :func:`measure_compile` for every (arch, n), in fp32 and, where it is the
    resolved ``--precision`` (bf16 on a CPU with native bf16), bf16."""
    import torch

    config = load_config(args.config)
    precisions = list(dict.fromkeys((OLD_PATH, resolve_precision(args.precision).effective)))
    # Cold compiles, as the first training on a machine pays them (no inductor cache on disk).
    with torch._inductor.config.patch(force_disable_caches=True), warnings.catch_warnings():
        warnings.filterwarnings("ignore", "dynamo_pgo force disabled")
        table = [
            measure_compile(arch, n, args.updates, config, p, args.compile_mode)
            for arch in dict.fromkeys(args.archs)
            for n in sorted(args.n)
            for p in precisions
        ]
    return {
        "table": table,
        "precisions": precisions,
        "precision_requested": args.precision,
        "cpu_capability": cpu_capability(),
        "torch": torch.__version__,
        "compile": {"backend": "inductor", "mode": args.compile_mode, "compiled": ["agent.mean", "agent.value"]},
        "warmup_updates": COMPILE_WARMUP_UPDATES,
        "updates": args.updates,
        "core": pinned_core(),
    }


def _timed_updates(arch: str, n: int, updates: int, config: dict, precision: str, core: int, barrier) -> list[float]:
    """One training pinned to ``core``: seconds of each of ``updates`` updates, timed once every
    process of the round has done its warm-up update (``barrier``)."""
    import torch

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {core})
    torch.set_num_threads(1)
    learner = _paper_learner(arch, n, config, precision)
    learner.step()
    barrier.wait()
    seconds = []
    for _ in range(updates):
        start = time.perf_counter()
        learner.step()
        seconds.append(time.perf_counter() - start)
    return seconds


def side_by_side(arch: str, n: int, updates: int, config: dict, precision: str, cores: int) -> dict:
    """Median seconds per paper-budget update of (arch, n) alone, then with ``cores`` identical
    trainings at once (one process per core, pinned), and their ratio ``slowdown``: the workflow
    runs ``--cores`` jobs at a time, and they share caches, memory bandwidth and, on a virtual
    machine, whatever the host shares under the vCPUs."""
    if updates < 1:
        raise ValueError(f"--updates must be >= 1, got {updates}")
    if not 1 <= cores <= len(MACHINE_CORES):
        raise ValueError(f"--cores must be in 1..{len(MACHINE_CORES)} (the usable cores), got {cores}")
    context = multiprocessing.get_context("spawn")

    def median_seconds(processes: int) -> float:
        with context.Manager() as manager, ProcessPoolExecutor(processes, mp_context=context) as pool:
            barrier = manager.Barrier(processes, timeout=900)  # a worker that fails breaks it, not hangs it
            runs = [
                pool.submit(_timed_updates, arch, n, updates, config, precision, core, barrier)
                for core in MACHINE_CORES[:processes]
            ]
            return float(np.median([s for run in runs for s in run.result()]))

    alone, together = median_seconds(1), median_seconds(cores)
    return {
        "arch": arch,
        "n": n,
        "processes": cores,
        "s_per_update_alone": round(alone, 4),
        "s_per_update_side_by_side": round(together, 4),
        "slowdown": round(together / alone, 3),
    }


def per_update_seconds(table: list[dict], key: str) -> dict[tuple[str, int], float]:
    """Seconds per update of every (arch, n) of the grid, interpolated linearly in n (flat beyond the ends)."""
    out = {}
    for arch in PAPER_ARCHS:
        rows = sorted((r for r in table if r["arch"] == arch), key=lambda r: r["n"])
        for n in GRID_N:
            out[arch, n] = float(np.interp(n, [r["n"] for r in rows], [r[key] for r in rows]))
    return out


def run(args: argparse.Namespace) -> dict:
    import torch

    torch.set_num_threads(1)
    if args.compile:
        return run_compile(args)
    if set(args.archs) != set(PAPER_ARCHS):
        raise ValueError(f"--archs applies to --compile only: the projection needs {', '.join(PAPER_ARCHS)}")
    config = load_config(args.config)
    precision = resolve_precision(args.precision).effective
    paper = resolve_preset(config, "paper").train
    table = [measure(arch, n, args.updates, config, precision) for arch in PAPER_ARCHS for n in sorted(args.n)]
    hours = {
        path: {
            f"{a}-n{n}": s * paper.updates / 3600
            for (a, n), s in per_update_seconds(table, f"s_per_update_{path}").items()
        }
        for path in dict.fromkeys((OLD_PATH, precision))
    }
    projection = hours[precision]
    return {
        "table": table,
        "precision": precision,
        "precision_requested": args.precision,
        "cpu_capability": cpu_capability(),
        "projected_paper_hours": round(sum(projection.values()) / args.cores, 2),
        "projected_paper_hours_fp32": round(sum(hours[OLD_PATH].values()) / args.cores, 2),
        "speedup_vs_fp32": round(sum(hours[OLD_PATH].values()) / sum(projection.values()), 2),
        "projected_hours_per_training": {k: round(v, 2) for k, v in projection.items()},
        "cores": args.cores,
        "core": pinned_core(),
        "paper_budget": dataclasses.asdict(paper),
    }
