"""The task family: what each episode of a batch of arms aims at, starts from and suffers.

The paper's task is one episode repeated: the same rest start, target, push and failed actuator.
:class:`~softarm.config.TaskParams`, :class:`~softarm.config.DisturbanceParams` and
:class:`~softarm.config.FailureParams` can instead draw these per episode; this module turns an
episode's uniform draws into its parameters (:func:`sample_tasks`), so that whoever supplies the
draws decides where the randomness comes from:

- evaluation: the draws of episode i under evaluation seed s are :func:`episode_draws` (s, i,
  ``EVALUATION``), a counter-based stream like the action noise (:mod:`softarm.streams`),
  so episode i depends on (policy, scenario, seed, i) only and shards stay independent;
- training: the k-th episode a training starts takes :func:`episode_draws` (training seed, k,
  ``TRAINING``) (:class:`TaskStream`, whose counter is checkpointed). The two streams differ even
  for equal seeds, so the evaluation's targets are held out (drawn independently of training's).

Every episode takes ``N_DRAWS`` uniforms in a fixed layout (``DRAW``), whatever is drawn, so an
option switched on or off never shifts another's draws; an episode's draws are the same in every
scenario and for every policy, so cells compare episode for episode.

The target family: the tips of circular arcs of the rod's length L, tangent to +x at the base,
with bending angle theta and bending plane phi (about +x, from +y toward +z):
g = L / theta * (sin theta, (1 - cos theta) cos phi, (1 - cos theta) sin phi). The paper's
target is theta = 1 rad, phi = pi/4.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from softarm.config import EnvConfig
from softarm.streams import counter_uniform

EVALUATION = 1
"""Stream of the evaluation episodes' draws (the second spawn key)."""
TRAINING = 2
"""Stream of a training's episodes' draws."""
DRAW = {
    "theta": 0,
    "phi": 1,
    "start_theta": 2,
    "start_phi": 3,
    "push_step": 4,
    "push_impulse": 5,
    "push_angle": 6,
    "failed_actuator": 7,
    "failure_step": 8,
    "path": 9,  # 8 draws: two sinusoids (frequency, phase) for theta, then for phi
}
"""Index of each parameter's uniform among an episode's draws."""
PATH_DRAWS = 8
N_DRAWS = DRAW["path"] + PATH_DRAWS
"""Uniforms per episode."""
PATH_WEIGHTS = (0.3, 0.2)
"""Amplitudes of a moving target's two sinusoids, as fractions of its range: with 0.5 in the middle
the path stays inside [low, high]."""


def episode_draws(seed: int, episodes: np.ndarray, stream: int) -> np.ndarray:
    """[E, N_DRAWS] uniforms in (0, 1) of episodes ``episodes`` under ``seed`` in ``stream``."""
    keys = np.stack(
        [np.random.SeedSequence(seed, spawn_key=(int(i), stream)).generate_state(2, np.uint64) for i in episodes]
    ).reshape(-1, 2)
    return counter_uniform(keys, np.zeros(len(keys), dtype=np.int64), N_DRAWS)


class TaskStream:
    """The draws of a training's episodes: the k-th episode started takes those of (seed, k)."""

    def __init__(self, seed: int, stream: int = TRAINING) -> None:
        self.seed = seed
        self.stream = stream
        self.count = 0
        """Episodes drawn so far (the stream's whole state)."""

    def draw(self, count: int) -> np.ndarray:
        episodes = np.arange(self.count, self.count + count)
        self.count += count
        return episode_draws(self.seed, episodes, self.stream)


def arc_tip(theta: np.ndarray, phi: np.ndarray, length: float) -> np.ndarray:
    """[..., 3] tip of the circular arc of ``length`` with bending angle ``theta`` in plane ``phi``
    (theta = 0: the straight rod)."""
    theta, phi = np.asarray(theta, dtype=np.float64), np.asarray(phi, dtype=np.float64)
    lateral = length * np.sin(theta / 2) * np.sinc(theta / (2 * np.pi))  # L (1 - cos theta) / theta
    return np.stack([length * np.sinc(theta / np.pi), lateral * np.cos(phi), lateral * np.sin(phi)], axis=-1)


def arc_angles(point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta, phi) of the arc tangent to +x at the base that passes through ``point`` [..., 3]:
    the inverse of :func:`arc_tip` for a point of the family (its chord makes theta / 2 with +x)."""
    lateral = np.hypot(point[..., 1], point[..., 2])
    return 2 * np.arctan2(lateral, point[..., 0]), np.arctan2(point[..., 2], point[..., 1])


def arc_points(point: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """[..., K, 3] points at arc-length ``fractions`` [K] (0 base, 1 ``point``) of the circular arc
    tangent to +x at the base that ends at ``point`` [..., 3] (a straight segment where it is on +x)."""
    theta, phi = arc_angles(point)
    chord = np.linalg.norm(point, axis=-1)
    # The arc's length from its chord: chord = length * sinc(theta / (2 pi)).
    length = chord / np.sinc(theta / (2 * np.pi))
    s = np.asarray(fractions, dtype=np.float64)
    return arc_tip(theta[..., None] * s, phi[..., None], 1.0) * (length[..., None] * s)[..., None]


def _rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """[..., 3, 3] rotations by ``angle`` [...] about unit ``axis`` [..., 3] (Rodrigues)."""
    k = np.zeros((*axis.shape[:-1], 3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    k = k - np.swapaxes(k, -1, -2)
    sin, cos = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + sin * k + (1 - cos) * (k @ k)


def bent_shape(
    theta: np.ndarray, phi: np.ndarray, rest_directors: np.ndarray, length: float, n_elements: int
) -> tuple[np.ndarray, np.ndarray]:
    """A perturbed start: node positions [K, N+1, 3] and element directors [K, 3, 3, N] of a discrete
    circular arc bent by ``theta`` [K] in plane ``phi`` [K], unstretched and unsheared.

    Element 0 stays along +x with the rest directors ``rest_directors`` [3, 3] (the clamp holds them);
    element j > 0 is turned by j theta / (N - 1) about (0, -sin phi, cos phi), so the tip's tangent is
    turned by theta and each node follows from the previous one along its element's tangent.
    """
    steps = np.arange(n_elements) / max(n_elements - 1, 1)
    angles = theta[:, None] * steps[None, :]  # [K, N]
    axis = np.stack([np.zeros_like(phi), -np.sin(phi), np.cos(phi)], axis=-1)  # [K, 3]
    rotations = _rotation(np.broadcast_to(axis[:, None, :], (*angles.shape, 3)), angles)  # [K, N, 3, 3]
    tangents = rotations[..., :, 0]  # R e_x
    positions = np.zeros((len(theta), n_elements + 1, 3))
    positions[:, 1:] = np.cumsum(tangents * (length / n_elements), axis=1)
    # Directors are rows d_i: the rotated frame's rows are d_i R^T.
    directors = np.einsum("ij,knlj->iknl", rest_directors, rotations)  # [3, K, N, 3]: row i, element n
    return positions, directors.transpose(1, 0, 3, 2)  # [K, 3 (row), 3 (component), N]


class EpisodeTasks(NamedTuple):
    """The parameters of B episodes; arrays [B] unless noted. -1 / NaN where a parameter does not
    apply (a fixed target's theta, a rest start, another scenario's push or failure)."""

    target: np.ndarray
    """[B, 3] the target at the episode's start [m]."""
    theta: np.ndarray
    phi: np.ndarray
    """The target's arc angles at the start [rad]; NaN for the fixed target."""
    start_theta: np.ndarray
    start_phi: np.ndarray
    """A perturbed start's bend and plane [rad]; NaN at rest."""
    push_step: np.ndarray
    """Control step of the impulse (int64); -1 outside the disturbance scenario."""
    push_force: np.ndarray
    """[B, 3] force held during that step [N]."""
    push_impulse: np.ndarray
    """|push_force| * control_dt [N s]; NaN outside the disturbance scenario."""
    push_angle: np.ndarray
    """Direction of the push in the y-z plane, atan2(f_z, f_y) [rad]; NaN outside the disturbance scenario."""
    failed_actuator: np.ndarray
    """Dead actuator (int64); -1 outside the actuator-failure scenario."""
    failure_step: np.ndarray
    """Control step from which it is dead (int64); -1 outside the actuator-failure scenario."""
    path: np.ndarray
    """[B, PATH_DRAWS] a moving target's angular frequencies [rad/s] and phases [rad], theta's then phi's."""

    def take(self, rows: np.ndarray) -> EpisodeTasks:
        return EpisodeTasks(*(a[rows] for a in self))

    def put(self, rows: np.ndarray, other: EpisodeTasks) -> None:
        """Write ``other``'s episodes into ``rows``, in place."""
        for mine, theirs in zip(self, other):
            mine[rows] = theirs


def needs_draws(config: EnvConfig, scenario: str) -> bool:
    """Whether an episode of ``scenario`` takes anything from its draws."""
    task = config.task
    return (
        task.target_mode != "fixed"
        or task.start != "rest"
        or (scenario == "disturbance" and config.disturbance.varies)
        or (scenario == "actuator_failure" and config.failure.varies)
    )


def _uniform_int(u: np.ndarray, bounds: tuple[int, int]) -> np.ndarray:
    low, high = bounds
    return np.minimum(low + np.floor(u * (high - low + 1)).astype(np.int64), high)


def _between(u: np.ndarray, bounds: tuple[float, float]) -> np.ndarray:
    return bounds[0] + (bounds[1] - bounds[0]) * u


def path_angles(config: EnvConfig, path: np.ndarray, time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta, phi) [B] of moving targets with ``path`` [B, PATH_DRAWS] at ``time`` [B] seconds."""
    out = []
    for i, bounds in enumerate((config.task.target_theta, config.task.target_phi)):
        w1, a1, w2, a2 = (path[:, 4 * i + k] for k in range(4))
        wave = 0.5 + PATH_WEIGHTS[0] * np.sin(w1 * time + a1) + PATH_WEIGHTS[1] * np.sin(w2 * time + a2)
        out.append(_between(wave, bounds))
    return out[0], out[1]


def target_at(config: EnvConfig, path: np.ndarray, time: np.ndarray) -> np.ndarray:
    """[B, 3] moving targets with ``path`` [B, PATH_DRAWS] at ``time`` [B] seconds."""
    theta, phi = path_angles(config, path, time)
    return arc_tip(theta, phi, config.physics.length)


def fixed_tasks(config: EnvConfig, n_sections: int, scenario: str, count: int) -> EpisodeTasks:
    """``count`` episodes of the paper's task in ``scenario``: every parameter at its fixed value."""
    disturbance, failure = config.disturbance, config.failure
    push = scenario == "disturbance"
    fail = scenario == "actuator_failure"
    force = np.asarray(disturbance.force, dtype=np.float64)
    nan = np.full(count, np.nan)
    return EpisodeTasks(
        target=np.tile(np.asarray(config.task.target, dtype=np.float64), (count, 1)),
        theta=nan.copy(),
        phi=nan.copy(),
        start_theta=nan.copy(),
        start_phi=nan.copy(),
        push_step=np.full(count, disturbance.step if push else -1, dtype=np.int64),
        push_force=np.tile(force if push else np.zeros(3), (count, 1)),
        push_impulse=np.full(count, np.linalg.norm(force) * config.task.control_dt if push else np.nan),
        push_angle=np.full(count, np.arctan2(force[2], force[1]) if push else np.nan),
        failed_actuator=np.full(count, failure.resolve(n_sections) if fail and not failure.random_actuator else -1),
        failure_step=np.full(count, failure.step if fail else -1, dtype=np.int64),
        path=np.zeros((count, PATH_DRAWS)),
    )


def sample_tasks(config: EnvConfig, n_sections: int, scenario: str, draws: np.ndarray) -> EpisodeTasks:
    """The episodes of ``draws`` [B, N_DRAWS] (uniforms in (0, 1)) in ``scenario``."""
    task, disturbance, failure = config.task, config.disturbance, config.failure
    count = draws.shape[0]
    tasks = fixed_tasks(config, n_sections, scenario, count)
    column = {name: draws[:, index] for name, index in DRAW.items()}
    if task.target_mode == "sampled":
        tasks.theta[:] = _between(column["theta"], task.target_theta)
        tasks.phi[:] = _between(column["phi"], task.target_phi)
    elif task.target_mode == "moving":
        u = draws[:, DRAW["path"] : DRAW["path"] + PATH_DRAWS]
        top = 2 * np.pi * task.target_frequency
        tasks.path[:, 0::2] = top * (0.5 + 0.5 * u[:, 0::2])  # angular frequencies in [0.5, 1] x top
        tasks.path[:, 1::2] = 2 * np.pi * u[:, 1::2]  # phases
        tasks.theta[:], tasks.phi[:] = path_angles(config, tasks.path, np.zeros(count))
    if task.target_mode != "fixed":
        tasks.target[:] = arc_tip(tasks.theta, tasks.phi, config.physics.length)
    if task.start == "perturbed":
        tasks.start_theta[:] = _between(column["start_theta"], task.start_theta)
        tasks.start_phi[:] = 2 * np.pi * column["start_phi"]
    if scenario == "disturbance":
        if disturbance.step_range is not None:
            tasks.push_step[:] = _uniform_int(column["push_step"], disturbance.step_range)
        if disturbance.impulse_range is not None or disturbance.random_direction:
            force = np.asarray(disturbance.force, dtype=np.float64)
            magnitude = np.full(count, np.linalg.norm(force))
            if disturbance.impulse_range is not None:
                magnitude = _between(column["push_impulse"], disturbance.impulse_range) / task.control_dt
            if disturbance.random_direction:
                angle = 2 * np.pi * column["push_angle"]
                direction = np.stack([np.zeros(count), np.cos(angle), np.sin(angle)], axis=1)
            else:
                direction = np.tile(force / np.linalg.norm(force), (count, 1))
            tasks.push_force[:] = magnitude[:, None] * direction
            tasks.push_impulse[:] = magnitude * task.control_dt
            tasks.push_angle[:] = np.arctan2(tasks.push_force[:, 2], tasks.push_force[:, 1])
    if scenario == "actuator_failure":
        if failure.random_actuator:
            tasks.failed_actuator[:] = _uniform_int(column["failed_actuator"], (0, n_sections - 1))
        if failure.step_range is not None:
            tasks.failure_step[:] = _uniform_int(column["failure_step"], failure.step_range)
    return tasks
