"""``softarm bench env``: control steps per second of the ways to simulate B arms.

- naive: ``gymnasium.vector.SyncVectorEnv`` over B single-arm envs, each its own PyElastica
  simulator with PyElastica's per-rod operators (how public PyElastica RL envs are built);
- batched: :class:`SoftArmVectorEnv`, B arms in one block with block-level operators;
- floor: bare PyElastica block stepping of B rods, no forcing, clamp or damping, from arms
  already in motion (a rod at rest lets the kernels skip work, which would flatter the floor).
All at the same dt and substeps, on one core, measured in one run.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from elastica import BaseSystemCollection, PositionVerlet

from softarm.bench import best_rates, pinned_core
from softarm.config import EnvConfig
from softarm.envs.gym_env import SoftArmEnv, SoftArmVectorEnv
from softarm.sim import N_NODES, BlockArmSimulator, make_rod, state_arrays

BATCH_SIZES = (1, 16, 64, 256)
REFERENCE_B = 64
WARM_STEPS = 50


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, default=8, help="sections (forcing points) per arm")
    parser.add_argument("--seconds", type=float, default=1.0, help="minimum time per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per row; the best counts")


class _BareCollection(BaseSystemCollection):
    pass


def _floor_work(num_arms: int, config: EnvConfig, rng: np.random.Generator):
    """Bare block stepping, started from arms in motion so the kernels do the work they do in an episode."""
    collection = _BareCollection()
    for _ in range(num_arms):
        collection.append(make_rod(config.physics))
    collection.finalize()
    moving = BlockArmSimulator(config.physics, num_arms, config.substeps)
    for _ in range(WARM_STEPS):
        moving.set_forces(rng.uniform(-15.0, 15.0, size=(num_arms, N_NODES, 3)))
        moving.advance()
    bare = state_arrays(next(collection.final_systems()))
    for name, array in moving.get_state().items():
        if name in bare:
            bare[name][...] = array
    stepper, dt, substeps = PositionVerlet(), np.float64(config.physics.dt), config.substeps
    clock = [np.float64(0.0)]

    def work() -> int:
        for _ in range(substeps):
            clock[0] = stepper.step(collection, clock[0], dt)
        return num_arms

    return work


def _env_work(env, num_arms: int, n: int, rng: np.random.Generator):
    env.reset(seed=0)
    f_max = 15.0

    def work() -> int:
        env.step(rng.uniform(-f_max, f_max, size=(num_arms, 3 * n)))
        return num_arms

    return work


def run(args: argparse.Namespace) -> dict:
    config, n = EnvConfig(), args.n
    rng = np.random.default_rng(0)
    naive_env = gym.vector.SyncVectorEnv(
        [lambda: SoftArmEnv(n, "nominal", config, backend="naive") for _ in range(REFERENCE_B)],
        autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP,
    )
    works = {("naive", REFERENCE_B): _env_work(naive_env, REFERENCE_B, n, rng)}
    for num_arms in BATCH_SIZES:
        env = SoftArmVectorEnv(num_arms, n, "nominal", config)
        works[("batched", num_arms)] = _env_work(env, num_arms, n, rng)
    works[("floor", REFERENCE_B)] = _floor_work(REFERENCE_B, config, rng)
    rates = best_rates(works, args.seconds, args.repeats)
    naive = rates[("naive", REFERENCE_B)]
    table = [
        {"kind": kind, "B": num_arms, "arm_steps_per_s": round(r, 1), "x_naive": round(r / naive, 2)}
        for (kind, num_arms), r in rates.items()
    ]
    batched = rates[("batched", REFERENCE_B)]
    return {
        "table": table,
        "n_sections": n,
        "dt": config.physics.dt,
        "substeps": config.substeps,
        "core": pinned_core(),
        "ratio_vs_naive": round(batched / naive, 2),
        "floor_over_batched": round(rates[("floor", REFERENCE_B)] / batched, 3),
    }
