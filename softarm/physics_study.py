"""The numerical study behind the chosen time step (docs/physics.md, ``softarm physics``).

- convergence: the tip trajectory of one fixed random force sequence over an episode, at
  dt, dt/2 and dt/4; the deviation from the dt/4 run measures the integration error;
- stability: every force component at +f_max for a whole episode.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from softarm.config import EnvConfig
from softarm.envs.core import forcing_nodes
from softarm.sim import N_NODES, BlockArmSimulator


def tip_trajectory(config: EnvConfig, n_sections: int, forces: np.ndarray) -> np.ndarray:
    """Tip positions [T, 3] of one arm driven by ``forces`` [T, n, 3] (N), one row per control step."""
    sim = BlockArmSimulator(config.physics, 1, config.substeps)
    nodes = forcing_nodes(n_sections)
    node_forces = np.zeros((1, N_NODES, 3))
    tips = np.empty((len(forces), 3))
    for step, f in enumerate(forces):
        node_forces[0, nodes] = f
        sim.set_forces(node_forces)
        sim.advance()
        tips[step] = sim.positions[0, -1]
    return tips


def with_dt(config: EnvConfig, dt: float) -> EnvConfig:
    return dataclasses.replace(config, physics=dataclasses.replace(config.physics, dt=dt))


def scripted_forces(config: EnvConfig, n_sections: int, steps: int) -> np.ndarray:
    """Forces [T, n, 3] of the scripted controller reaching for the target (large motion)."""
    from softarm.envs.core import ArmBatch
    from softarm.evaluation.policies import ScriptedPolicy

    policy = ScriptedPolicy(n_sections, config)
    batch = ArmBatch(
        n_sections,
        1,
        config=dataclasses.replace(config, task=dataclasses.replace(config.task, success_radius=1e-9, horizon=steps)),
        autoreset=False,
    )
    state, forces = batch.reset(), np.empty((steps, n_sections, 3))
    for step in range(steps):
        forces[step] = batch.applied_forces(policy.act(state, None))[0]
        state = batch.step(forces[step].reshape(1, -1)).state
    return forces


def convergence(
    config: EnvConfig, n_sections: int, steps: int | None = None, seed: int = 0, sequence: str = "random"
) -> dict:
    """Max tip deviation [m] of the runs at dt and dt/2 from the run at dt/4.

    ``sequence`` "random": uniform forces in [-f_max, f_max], fixed by ``seed``; "reaching":
    the scripted controller's forces, replayed open loop (the arm travels to the target).
    """
    steps = steps or config.task.horizon
    f_max = config.task.f_max
    if sequence == "random":
        forces = np.random.default_rng(seed).uniform(-f_max, f_max, size=(steps, n_sections, 3))
    else:
        forces = scripted_forces(config, n_sections, steps)
    dt = config.physics.dt
    tips = {k: tip_trajectory(with_dt(config, dt / k), n_sections, forces) for k in (1, 2, 4)}
    deviation = {k: float(np.linalg.norm(tips[k] - tips[4], axis=1).max()) for k in (1, 2)}
    return {
        "n": n_sections,
        "sequence": sequence,
        "dt": dt,
        "steps": steps,
        "max_dev_dt_vs_dt4_m": deviation[1],
        "max_dev_dt2_vs_dt4_m": deviation[2],
        "tip_travel_m": float(np.linalg.norm(tips[4] - tips[4][0], axis=1).max()),
    }


def full_force_stability(config: EnvConfig, n_sections: int) -> dict:
    """All components at +f_max at every forcing point for a whole episode."""
    steps = config.task.horizon
    sim = BlockArmSimulator(config.physics, 1, config.substeps)
    node_forces = np.zeros((1, N_NODES, 3))
    node_forces[0, forcing_nodes(n_sections)] = config.task.f_max
    sim.set_forces(node_forces)
    finite, reach = True, 0.0
    for _ in range(steps):
        sim.advance()
        pos = sim.positions[0]
        finite = finite and bool(np.isfinite(pos).all())
        reach = max(reach, float(np.linalg.norm(pos, axis=1).max()))
    return {"n": n_sections, "steps": steps, "finite": finite, "max_node_distance_m": reach}
