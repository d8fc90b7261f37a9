"""The reaching task over a batch of B arms, as arrays (the paper's section II.C-D).

:class:`ArmBatch` is the one implementation of the task: it composes the rod simulator
(:mod:`softarm.sim`), the forcing points and the scenarios, and steps them, with the state and
observations of :mod:`softarm.envs.observations`, the reward and termination rules of
:mod:`softarm.envs.reward` and the per-episode draws of :mod:`softarm.envs.task`. The Gymnasium
single and vector environments and the PettingZoo view are thin adapters over it; the learners
and the evaluator use it directly.

Shapes: B arms, n sections (forcing points), state dimension 6n+3, agent observation
dimension 6n+4 (``env.observation.kind: full``, the paper's) or 10+14k (``local`` with
``neighbours: k``), action dimension 3n (n blocks of 3 force components, in N).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from softarm.config import MAX_SECTIONS, N_ELEMENTS, SCENARIOS, EnvConfig
from softarm.envs import task as tasks_
from softarm.envs.observations import agent_obs_dim, agent_observations, state_dim
from softarm.envs.reward import blown_up, rewards, successes
from softarm.sim import BlockArmSimulator, NaiveArmSimulator

BACKENDS = {"block": BlockArmSimulator, "naive": NaiveArmSimulator}


def forcing_nodes(n_sections: int, n_elements: int = N_ELEMENTS) -> np.ndarray:
    """Node indices of the n forcing points on a rod of ``n_elements``: evenly spread, the last one
    at the tip (node 12 of the paper's rod)."""
    check_n_sections(n_sections)
    return np.floor(n_elements * np.arange(1, n_sections + 1) / n_sections + 0.5).astype(np.intp)


def check_n_sections(n_sections: Any) -> int:
    if (
        isinstance(n_sections, bool)
        or not isinstance(n_sections, (int, np.integer))
        or not (1 <= n_sections <= MAX_SECTIONS)
    ):
        raise ValueError(f"n_sections must be an integer in 1..{MAX_SECTIONS}, got {n_sections!r}")
    return int(n_sections)


def check_scenario(scenario: Any) -> str:
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}; got {scenario!r}")
    return scenario


class StepResult(NamedTuple):
    """One control step of B arms. Arrays are [B] unless noted."""

    state: np.ndarray
    """[B, 6n+3] state to act on next: the first state of a new episode where one ended."""
    final_state: np.ndarray
    """[B, 6n+3] state the step reached, before any autoreset (for bootstrapping)."""
    reward: np.ndarray
    """Centralised team reward r = lambda_d * Delta_tip - lambda_a * mean_i ||f_i|| / f_max."""
    agent_rewards: np.ndarray
    """[B, n] r_i = 0.5 lambda_d Delta_tip + 0.5 lambda_d Delta_i - lambda_a ||f_i|| / f_max."""
    terminated: np.ndarray
    """Success or numerical blow-up."""
    truncated: np.ndarray
    """Horizon reached without termination."""
    success: np.ndarray
    unstable: np.ndarray
    tip_distance: np.ndarray
    """||p_tip - g|| after the step [m] (the last finite value for an unstable arm)."""
    episode_step: np.ndarray
    """Control steps taken in the episode this step belongs to (1 after the first step)."""
    action_norm: np.ndarray
    """L2 norm of the joint applied force vector [N]."""
    positions: np.ndarray
    """[B, N_NODES, 3] node positions of every rod [m], like ``state`` after any reset this step made
    (at rest where an episode ended and was autoreset, or where an arm blew up)."""


class ArmBatch:
    """B arms performing the reaching task in one scenario.

    ``autoreset=True`` (what the learners use) writes the start state of a new episode into arms
    whose episode ended within the same ``step``; :attr:`StepResult.final_state` keeps what they
    reached. With ``autoreset=False`` ended arms keep their state until :meth:`reset_arms`.

    Each arm's episode has its own parameters (:attr:`tasks`, :mod:`softarm.envs.task`): in the
    paper's task they are the config's fixed values; where the config draws some per episode
    (target, start, push, failure), :meth:`reset_arms` takes the draws it is given or, for the
    autoreset and :meth:`reset`, those of ``task_stream`` (default: the training stream of seed 0).
    """

    def __init__(
        self,
        n_sections: int,
        num_arms: int = 1,
        scenario: str = "nominal",
        config: EnvConfig | None = None,
        autoreset: bool = True,
        backend: str = "block",
        task_stream: tasks_.TaskStream | None = None,
    ) -> None:
        self.n = check_n_sections(n_sections)
        self.scenario = check_scenario(scenario)
        if isinstance(num_arms, bool) or not isinstance(num_arms, (int, np.integer)) or num_arms < 1:
            raise ValueError(f"num_arms must be an integer >= 1, got {num_arms!r}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}; got {backend!r}")
        self.config = config = config or EnvConfig()
        self.num_arms = int(num_arms)
        self.autoreset = autoreset
        self.task = config.task
        config.check_sections(self.n)
        config.check_scenario(scenario)
        self.nodes = forcing_nodes(self.n, config.physics.n_elements)
        failure = config.failure
        self.failed_actuator = (
            failure.resolve(self.n) if scenario == "actuator_failure" and not failure.random_actuator else None
        )
        """The failed actuator where it is the same in every episode (else None: see :attr:`tasks`)."""
        fixed_push = config.disturbance.step_range is None
        self.disturbance_step = config.disturbance.step if scenario == "disturbance" and fixed_push else None
        """The impulse's step where it is the same in every episode (else None: see :attr:`tasks`)."""
        self.target = np.asarray(config.task.target, dtype=np.float64)
        """The fixed target (``task.target``); each arm's current one is in :attr:`targets`."""
        self.draws = tasks_.needs_draws(config, scenario)
        """Whether an episode takes draws (a target, start, push or failure of its own)."""
        self.task_stream = task_stream or (tasks_.TaskStream(0) if self.draws else None)
        self.sim = BACKENDS[backend](config.physics, self.num_arms, config.substeps)

        rest = self.sim.positions[0]
        self.rest_positions = rest
        """[n_nodes, 3] node positions at rest."""
        self._rest_p = rest[self.nodes]
        self._rest_d = np.linalg.norm(self._rest_p - self.target, axis=-1)
        self._node_forces = np.zeros((self.num_arms, self.sim.n_nodes, 3))
        self.tasks = tasks_.fixed_tasks(config, self.n, scenario, self.num_arms)
        """Each arm's episode parameters (:class:`softarm.envs.task.EpisodeTasks`)."""
        self.targets = self.tasks.target.copy()
        """[B, 3] each arm's target now (it moves with ``task.target_mode: moving``)."""
        self.inside = np.zeros(self.num_arms, dtype=np.int64)
        """Consecutive control steps each tip has been within the success radius."""
        self.p = np.empty((self.num_arms, self.n, 3))
        self.f = np.empty((self.num_arms, self.n, 3))
        self.d = np.empty((self.num_arms, self.n))
        self.t = np.zeros(self.num_arms, dtype=np.int64)
        self._clear(np.arange(self.num_arms))

    @property
    def state_dim(self) -> int:
        return state_dim(self.n)

    @property
    def agent_obs_dim(self) -> int:
        return agent_obs_dim(self.n, self.config.observation)

    @property
    def action_dim(self) -> int:
        return 3 * self.n

    @property
    def rest_tip_distance(self) -> float:
        """Distance from the rest tip to the fixed target (``task.target``)."""
        return float(self._rest_d[-1])

    @property
    def tip_distance(self) -> np.ndarray:
        """[B] each tip's distance to its target now [m]."""
        return self.d[:, -1].copy()

    def _clear(self, arms: np.ndarray) -> None:
        if self.draws:
            self.targets[arms] = self.tasks.target[arms]
            self.p[arms] = self.sim.node_positions(self.nodes)[arms]
            self.d[arms] = np.linalg.norm(self.p[arms] - self.targets[arms, None, :], axis=-1)
        else:
            self.p[arms] = self._rest_p
            self.d[arms] = self._rest_d
        self.f[arms] = 0.0
        self.t[arms] = 0
        self.inside[arms] = 0

    def reset(self) -> np.ndarray:
        """Start a new episode in every arm; returns the state [B, 6n+3]."""
        self.reset_arms(np.arange(self.num_arms))
        return self.state()

    def reset_arms(self, arms: np.ndarray, draws: np.ndarray | None = None) -> None:
        """Start a new episode in ``arms`` (indices), in place: at rest, or where :attr:`draws`, with
        the parameters of ``draws`` [len(arms), N_DRAWS] (default: the next of :attr:`task_stream`)."""
        arms = np.asarray(arms, dtype=np.intp)
        if arms.size:
            self.sim.reset_arms(arms)
            if self.draws:
                if draws is None:
                    draws = self.task_stream.draw(arms.size)
                episodes = tasks_.sample_tasks(self.config, self.n, self.scenario, draws)
                self.tasks.put(arms, episodes)
                if self.task.start == "perturbed":
                    positions, directors = tasks_.bent_shape(
                        episodes.start_theta,
                        episodes.start_phi,
                        self.sim.rest_directors,
                        self.config.physics.length,
                        self.config.physics.n_elements,
                    )
                    self.sim.set_shapes(arms, positions, directors)
            self._clear(arms)

    def start_clocks(self, steps: np.ndarray) -> None:
        """Set each arm's episode step counter to ``steps`` [B], so that its current episode is
        truncated after horizon - steps more steps (the trainer staggers its arms with this)."""
        steps = np.asarray(steps, dtype=np.int64)
        if steps.shape != self.t.shape or steps.min() < 0 or steps.max() >= self.config.task.horizon:
            raise ValueError(f"steps must be {self.t.shape} integers in [0, horizon), got {steps!r}")
        self.t[...] = steps

    def state(self) -> np.ndarray:
        """Global state s = [p_1..p_n, f_1..f_n, g], [B, 6n+3] (g: each arm's target now)."""
        batch = self.num_arms
        return np.concatenate([self.p.reshape(batch, -1), self.f.reshape(batch, -1), self.targets], axis=1)

    def agent_observations(self, state: np.ndarray | None = None) -> np.ndarray:
        """[B, n, agent_obs_dim] per-agent observations of ``state`` (default: the current one),
        as ``config.observation`` defines them."""
        return agent_observations(self.state() if state is None else state, self.n, self.config.observation)

    def applied_forces(self, actions: np.ndarray) -> np.ndarray:
        """Forces [B, n, 3] the actuators produce for ``actions`` [B, 3n]: clipped, failures zeroed."""
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_arms, 3 * self.n):
            raise ValueError(f"actions must have shape {(self.num_arms, 3 * self.n)}, got {actions.shape}")
        if not np.isfinite(actions).all():
            raise ValueError("actions must be finite")
        f_max = self.task.f_max
        forces = np.clip(actions, -f_max, f_max).reshape(self.num_arms, self.n, 3)
        if self.scenario == "actuator_failure":
            failed = self.tasks.failed_actuator
            dead = np.flatnonzero((failed >= 0) & (self.t >= self.tasks.failure_step))
            forces[dead, failed[dead]] = 0.0
        return forces

    def step(self, actions: np.ndarray) -> StepResult:
        """Apply ``actions`` [B, 3n] (N) for one control step."""
        task = self.task
        forces = self.applied_forces(actions)
        node_forces = self._node_forces
        if self.scenario == "disturbance":
            node = self.config.disturbance.node
            node_forces[:, node] = 0.0
            node_forces[:, self.nodes] = forces
            hit = self.t == self.tasks.push_step
            node_forces[hit, node] += self.tasks.push_force[hit]
        else:
            node_forces[:, self.nodes] = forces
        self.sim.set_forces(node_forces)
        self.sim.advance()
        self.t += 1
        if task.target_mode == "moving":
            self.targets = tasks_.target_at(self.config, self.tasks.path, self.t * task.control_dt)

        p = self.sim.node_positions(self.nodes)
        unstable = blown_up(p, task)
        if unstable.any():
            p[unstable] = self.p[unstable]
        diff = p - self.targets[:, None, :]
        d = np.sqrt(np.einsum("bni,bni->bn", diff, diff))
        delta = self.d - d
        cost = np.sqrt(np.einsum("bni,bni->bn", forces, forces)) / task.f_max
        reward, agent_rewards = rewards(task, delta, cost)
        self.p, self.f, self.d = p, forces, d

        tip_distance = d[:, -1].copy()  # not a view: an autoreset below rewrites self.d (= d)
        within = (tip_distance <= task.success_radius) & ~unstable
        self.inside = np.where(within, self.inside + 1, 0)
        success = successes(task, within, self.inside)
        terminated = success | unstable
        truncated = (self.t >= task.horizon) & ~terminated
        final_state = self.state()
        episode_step = self.t.copy()
        action_norm = np.sqrt(np.einsum("bn,bn->b", cost, cost)) * task.f_max

        state = final_state
        done = np.flatnonzero(terminated | truncated)
        if self.autoreset and done.size:
            self.reset_arms(done)
            state = self.state()
        elif unstable.any():
            # A blown-up arm is put back at rest at once, so that no non-finite value stays in the block.
            self.sim.reset_arms(np.flatnonzero(unstable))
        return StepResult(
            state=state,
            final_state=final_state,
            reward=reward,
            agent_rewards=agent_rewards,
            terminated=terminated,
            truncated=truncated,
            success=success,
            unstable=unstable,
            tip_distance=tip_distance,
            episode_step=episode_step,
            action_norm=action_norm,
            positions=self.sim.positions,
        )

    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue every arm mid-episode (for checkpoints); beyond the paper's
        task, each arm's episode parameters, its steps within the radius and the task stream's counter."""
        sim = {f"sim.{k}": v for k, v in self.sim.get_state().items()}
        state = sim | {"p": self.p.copy(), "f": self.f.copy(), "d": self.d.copy(), "t": self.t.copy()}
        if self.draws or self.task.success != "reach":
            state |= {f"task.{k}": v.copy() for k, v in self.tasks._asdict().items()}
            state |= {"task.targets": self.targets.copy(), "task.inside": self.inside.copy()}
            if self.task_stream is not None:
                state["task.count"] = np.array([self.task_stream.count], dtype=np.int64)
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.sim.set_state({k[4:]: v for k, v in state.items() if k.startswith("sim.")})
        self.p[...] = state["p"]
        self.f[...] = state["f"]
        self.d[...] = state["d"]
        self.t[...] = state["t"]
        # A state of the paper's task has no task.* entries: its parameters are the fixed ones.
        for name, array in self.tasks._asdict().items():
            if f"task.{name}" in state:
                array[...] = state[f"task.{name}"]
        if "task.targets" in state:
            self.targets[...] = state["task.targets"]
            self.inside[...] = state["task.inside"]
        if "task.count" in state and self.task_stream is not None:
            self.task_stream.count = int(state["task.count"][0])
