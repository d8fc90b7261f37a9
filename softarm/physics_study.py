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
from softarm.sim import BlockArmSimulator


def tip_trajectory(config: EnvConfig, n_sections: int, forces: np.ndarray) -> np.ndarray:
    """Tip positions [T, 3] of one arm driven by ``forces`` [T, n, 3] (N), one row per control step."""
    sim = BlockArmSimulator(config.physics, 1, config.substeps)
    nodes = forcing_nodes(n_sections, config.physics.n_elements)
    node_forces = np.zeros((1, sim.n_nodes, 3))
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
    node_forces = np.zeros((1, sim.n_nodes, 3))
    node_forces[0, forcing_nodes(n_sections, config.physics.n_elements)] = config.task.f_max
    sim.set_forces(node_forces)
    finite, reach = True, 0.0
    for _ in range(steps):
        sim.advance()
        pos = sim.positions[0]
        finite = finite and bool(np.isfinite(pos).all())
        reach = max(reach, float(np.linalg.norm(pos, axis=1).max()))
    return {"n": n_sections, "steps": steps, "finite": finite, "max_node_distance_m": reach}


def with_elements(config: EnvConfig, n_elements: int, dt: float | None = None) -> EnvConfig:
    """``config`` on a rod of ``n_elements``, at ``dt`` (default: the paper's dt scaled by 12 / n_elements,
    so the element's wave-crossing time keeps its ratio to the step)."""
    dt = dt if dt is not None else config.physics.dt * config.physics.n_elements / n_elements
    return dataclasses.replace(config, physics=dataclasses.replace(config.physics, n_elements=n_elements, dt=dt))


def _with_damping(config: EnvConfig, damping: float) -> EnvConfig:
    return dataclasses.replace(config, physics=dataclasses.replace(config.physics, damping=damping))


def beam_figures(config: EnvConfig) -> dict:
    """The continuum cantilever's figures of ``config``'s rod (Euler-Bernoulli, clamped-free):
    bending stiffness EI, static tip compliance L^3 / 3EI and first bending mode 1.8751^2 sqrt(EI / (rho A L^4))."""
    physics = config.physics
    area = np.pi * physics.radius**2
    ei = physics.youngs_modulus * np.pi * physics.radius**4 / 4
    return {
        "EI_Nm2": ei,
        "compliance_m_per_N": physics.length**3 / (3 * ei),
        "first_mode_rad_s": 1.875104**2 * np.sqrt(ei / (physics.density * area * physics.length**4)),
    }


def static_tip_deflection(
    config: EnvConfig, force: float = 0.01, seconds: float = 6.0
) -> tuple[float, BlockArmSimulator]:
    """Tip deflection [m] of the arm under a small static tip force ``force`` [N] along +z, and the
    simulator at rest in that shape. The arm settles with damping 6 1/s (about critical for the
    first mode) for ``seconds``; the deflection changes by under 1e-6 of itself over the last second."""
    settled = _with_damping(config, 6.0)
    sim = BlockArmSimulator(settled.physics, 1, settled.substeps)
    forces = np.zeros((1, sim.n_nodes, 3))
    forces[0, -1, 2] = force
    sim.set_forces(forces)
    steps = round(seconds / config.task.control_dt)
    for _ in range(steps):
        sim.advance()
    return float(sim.positions[0, -1, 2]), sim


def first_bending_mode(config: EnvConfig, seconds: float = 6.0) -> float:
    """First bending mode [rad/s] of the undamped arm: released from its static shape under a small
    tip force, the tip's period between upward zero crossings of its deflection (the first mode
    dominates that shape)."""
    _, held = static_tip_deflection(config)
    free = _with_damping(config, 0.0)
    sim = BlockArmSimulator(free.physics, 1, free.substeps)
    sim.set_state(held.get_state())
    sim.set_forces(np.zeros((1, sim.n_nodes, 3)))
    dt = config.task.control_dt
    z = np.empty(round(seconds / dt) + 1)
    z[0] = sim.positions[0, -1, 2]
    for step in range(1, len(z)):
        sim.advance()
        z[step] = sim.positions[0, -1, 2]
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = (up + z[up] / (z[up] - z[up + 1])) * dt  # linear interpolation between the steps
    if len(crossings) < 2:
        raise ValueError(f"fewer than two periods in {seconds} s: no first-mode frequency")
    return float(2 * np.pi / np.diff(crossings).mean())


def spatial_convergence(
    config: EnvConfig, elements: tuple[int, ...] = (12, 24, 48), n_sections: int = 4, steps: int | None = None
) -> list[dict]:
    """The arm at each element count of ``elements`` (dt scaled as :func:`with_elements` does):
    static tip compliance and first bending mode against the continuum beam's, and the largest
    distance of the tip trajectory under the scripted controller's forces (computed on ``config``'s
    arm, replayed open loop at the same physical points) from that of the finest rod."""
    beam = beam_figures(config)
    forces = scripted_forces(config, n_sections, steps or config.task.horizon)
    rows, tips = [], {}
    force = 0.01
    for count in elements:
        fine = with_elements(config, count)
        deflection, _ = static_tip_deflection(fine, force)
        tips[count] = tip_trajectory(fine, n_sections, forces)
        rows.append(
            {
                "n_elements": count,
                "dt": fine.physics.dt,
                "compliance_vs_beam": deflection / force / beam["compliance_m_per_N"],
                "first_mode_rad_s": first_bending_mode(fine),
                "beam_first_mode_rad_s": beam["first_mode_rad_s"],
            }
        )
    finest = tips[max(elements)]
    for row in rows:
        row["max_tip_dev_vs_finest_mm"] = 1e3 * float(np.linalg.norm(tips[row["n_elements"]] - finest, axis=1).max())
        row["tip_travel_m"] = float(np.linalg.norm(finest - finest[0], axis=1).max())
    return rows
