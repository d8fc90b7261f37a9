"""The task, its scenarios and the agents' observation, and :class:`EnvConfig`, which composes
them with the rod's physics (:class:`~softarm.config.physics.PhysicsParams`).

Every task parameter of the soft arm lives here, once, with its unit. The defaults are the
paper's section III. ``config.yaml`` overrides them through
:func:`~softarm.config.fields.from_mapping`, which rejects unknown keys and wrong types by name.
Every numeric field has a sane :class:`~softarm.config.fields.Range` (in its docstring, and in
the class's ``RANGES``), checked when the dataclass is built, so a value that would overflow,
exhaust memory or never finish inside a job is refused before any job.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from softarm.config.fields import Range, check_choices, check_interval, check_ranges
from softarm.config.names import (
    MAX_ELEMENTS,
    MAX_SECTIONS,
    MAX_STEPS,
    MAX_SUBSTEPS,
    N_ELEMENTS,
    OBSERVATIONS,
    STARTS,
    SUCCESS_RULES,
    TARGET_MODES,
)
from softarm.config.physics import PhysicsParams


@dataclass(frozen=True)
class TaskParams:
    """The reaching task of the paper (section II.D and III)."""

    control_dt: float = 2.0e-3
    """Duration of one control step [s] (paper: 2e-3 s); in (0, 10]."""
    horizon: int = 1000
    """Control steps before truncation; in 1..1000000 (MAX_STEPS)."""
    f_max: float = 15.0
    """Bound on each force component at a forcing point [N] (paper: 15 N); in (0, 1e6]."""
    success_radius: float = 0.03
    """Tip-to-target distance that ends an episode as a success [m] (paper: 0.03 m); in (0, 10]."""
    target: tuple[float, float, float] = (0.8415, 0.3251, 0.3251)
    """Fixed target g [m]: the tip of a 1-rad circular arc of length L, tilted 45 deg out of plane;
    each coordinate in [-100, 100]."""
    lambda_d: float = 10.0
    """Weight of the distance improvement in the reward (paper: 10); in (0, 1e6]."""
    lambda_a: float = 1.0e-3
    """Weight of the effort cost in the reward (paper: 1e-3); in [0, 1e6]."""
    blowup_distance: float = 10.0
    """A node farther than this from the base [m] counts as a numerical blow-up (unstable); in (0, 1e6]."""
    target_mode: str = "fixed"
    """Where an episode's target g comes from (TARGET_MODES): "fixed", ``target`` (the paper's);
    "sampled", drawn per episode from the workspace family, the tip of a circular arc of length L
    with bending angle in ``target_theta`` and bending plane in ``target_phi`` (softarm.envs.task);
    "moving", a smooth random path of such tips (``target_frequency``)."""
    target_theta: tuple[float, float] = (0.3, 1.5)
    """Range [low, high] of the family's bending angle theta [rad], drawn uniformly; each end in
    [0, 3.14159]. The paper's target is theta = 1."""
    target_phi: tuple[float, float] = (0.0, 2 * math.pi)
    """Range [low, high] of the family's bending plane phi [rad] about +x, from +y toward +z, drawn
    uniformly; at most 2 pi wide, each end in [-6.28319, 6.28319]. The paper's target is phi = pi/4."""
    target_frequency: float = 0.25
    """A moving target's theta and phi each follow two sinusoids whose frequencies are drawn in
    [0.5, 1] times this [Hz]; in (0, 100]."""
    start: str = "rest"
    """How an episode starts (STARTS): "rest", straight (the paper's); "perturbed", at rest in a circular
    arc (the clamped element 0 straight) bent by an angle drawn in ``start_theta`` in a plane drawn in
    [0, 2 pi), released at the first step."""
    start_theta: tuple[float, float] = (0.0, 0.5)
    """Range [low, high] of a perturbed start's bending angle [rad]; each end in [0, 3.14159]."""
    success: str = "reach"
    """What ends an episode as a success (SUCCESS_RULES): "reach", the first step with the tip within
    ``success_radius`` (the paper's); "hold", ``hold_steps`` consecutive such steps; "none", nothing
    (every episode runs to the horizon: tracking)."""
    hold_steps: int = 50
    """Consecutive control steps within the radius that make a "hold" success (50 = 0.1 s); in
    1..1000000, and at most ``horizon``."""

    RANGES: ClassVar[dict[str, Range]] = {
        "control_dt": Range(0, 10, open_low=True),
        "horizon": Range(1, MAX_STEPS),
        "f_max": Range(0, 1e6, open_low=True),
        "success_radius": Range(0, 10, open_low=True),
        "target": Range(-100, 100),
        "lambda_d": Range(0, 1e6, open_low=True),
        "lambda_a": Range(0, 1e6),
        "blowup_distance": Range(0, 1e6, open_low=True),
        "target_theta": Range(0, math.pi),
        "target_phi": Range(-2 * math.pi, 2 * math.pi),
        "target_frequency": Range(0, 100, open_low=True),
        "start_theta": Range(0, math.pi),
        "hold_steps": Range(1, MAX_STEPS),
    }

    def __post_init__(self) -> None:
        if len(self.target) != 3:
            raise ValueError(f"task.target must be three finite numbers, got {self.target!r}")
        check_ranges(self, "task")
        check_choices(self, "task", {"target_mode": TARGET_MODES, "start": STARTS, "success": SUCCESS_RULES})
        for name in ("target_theta", "target_phi", "start_theta"):
            check_interval(f"task.{name}", getattr(self, name))
        if self.target_phi[1] - self.target_phi[0] > 2 * math.pi:
            raise ValueError(f"task.target_phi must be at most 2 pi wide, got {list(self.target_phi)}")
        if self.success == "hold" and self.hold_steps > self.horizon:
            raise ValueError(f"task.hold_steps={self.hold_steps} must be at most task.horizon={self.horizon}")

    @property
    def varies(self) -> bool:
        """Whether episodes differ from the paper's (a target, a start or a success rule of their own)."""
        return (self.target_mode, self.start, self.success) != ("fixed", "rest", "reach")


@dataclass(frozen=True)
class DisturbanceParams:
    """Scenario 2: an impulse at the mid-span node (node 6 of 0..12)."""

    step: int = 30
    """Control step (0-based, within the episode) during which the impulse acts; in 0..1000000 (MAX_STEPS)."""
    force: tuple[float, float, float] = (0.0, -707.1, -707.1)
    """Force held for that one control step [N], 1000 N away from the target; impulse = force * control_dt (2 N s);
    each component in [-1e7, 1e7]."""
    node: int = N_ELEMENTS // 2
    """Node that receives the impulse (mid-span of the paper's 12 elements); in 1..1000 (MAX_ELEMENTS),
    and at most ``physics.n_elements``."""
    step_range: tuple[int, int] | None = None
    """If set, [low, high]: the onset step is drawn per episode, uniformly among low..high, instead of
    ``step``; each end in 0..1000000."""
    impulse_range: tuple[float, float] | None = None
    """If set, [low, high]: the impulse [N s] is drawn per episode, uniformly, instead of
    |force| * control_dt (the force held for the step is impulse / control_dt); each end in [0, 10000]."""
    random_direction: bool = False
    """Draw the impulse's direction per episode, uniformly among those perpendicular to the rod at rest
    (the y-z plane), instead of ``force``'s."""

    RANGES: ClassVar[dict[str, Range]] = {
        "step": Range(0, MAX_STEPS),
        "force": Range(-1e7, 1e7),
        "node": Range(1, MAX_ELEMENTS),
        "step_range": Range(0, MAX_STEPS),
        "impulse_range": Range(0, 1e4),
    }

    def __post_init__(self) -> None:
        if len(self.force) != 3:
            raise ValueError(f"disturbance.force must be three finite numbers, got {self.force!r}")
        check_ranges(self, "disturbance")
        check_interval("disturbance.step_range", self.step_range)
        check_interval("disturbance.impulse_range", self.impulse_range)
        if self.impulse_range is not None and not self.random_direction and not any(self.force):
            raise ValueError(
                "disturbance.impulse_range needs a direction: a nonzero disturbance.force or random_direction: true"
            )

    @property
    def varies(self) -> bool:
        """Whether the impulse differs between episodes."""
        return self.step_range is not None or self.impulse_range is not None or self.random_direction


@dataclass(frozen=True)
class FailureParams:
    """Scenario 3: one actuator outputs zero force from ``step`` to the end of the episode."""

    actuator: int | None = None
    """Index 0..n-1 of the failed actuator; None picks the middle one, (n - 1) // 2; in 0..11
    (MAX_SECTIONS - 1), and below every n it is used with."""
    step: int = 0
    """Control step from which the actuator is dead; in 0..1000000 (MAX_STEPS)."""
    random_actuator: bool = False
    """Draw the failed actuator per episode, uniformly among 0..n-1, instead of ``actuator``."""
    step_range: tuple[int, int] | None = None
    """If set, [low, high]: the failure's onset is drawn per episode, uniformly among low..high, instead
    of ``step``; each end in 0..1000000."""

    RANGES: ClassVar[dict[str, Range]] = {
        "actuator": Range(0, MAX_SECTIONS - 1),
        "step": Range(0, MAX_STEPS),
        "step_range": Range(0, MAX_STEPS),
    }

    def __post_init__(self) -> None:
        check_ranges(self, "failure")
        check_interval("failure.step_range", self.step_range)
        if self.random_actuator and self.actuator is not None:
            raise ValueError(f"failure.actuator={self.actuator} and failure.random_actuator: true exclude each other")

    @property
    def varies(self) -> bool:
        """Whether the failure differs between episodes."""
        return self.random_actuator or self.step_range is not None

    def resolve(self, n_sections: int) -> int:
        actuator = (n_sections - 1) // 2 if self.actuator is None else self.actuator
        if not 0 <= actuator < n_sections:
            raise ValueError(
                f"failure.actuator must be in 0..{n_sections - 1} for n_sections={n_sections}, got {actuator}"
            )
        return actuator


@dataclass(frozen=True)
class ObservationParams:
    """What agent i of ``mappo``, ``mappo_nomsg`` and ``ippo`` observes (softarm.envs.observations).

    ``full``: the paper's o_i = [id_i, p_i, f_i, g, p_-i, f_-i], every section (6n+4 entries).
    ``local``: o_i = [id_i, p_i, f_i, g] and the positions and forces of the sections within
    ``neighbours`` = k of i along the arm, zero where the arm ends, with a mask that says which
    of those 2k sections exist (10 + 14k entries). The centralised critic and ``ppo`` see the
    state s either way.
    """

    kind: str = "full"
    """``full`` or ``local`` (OBSERVATIONS)."""
    neighbours: int | None = None
    """k of ``local``: agent i also observes sections i-k..i+k; in 0..11 (MAX_SECTIONS - 1), and at
    most n - 1 for every n it is used with; null (the only value) with ``full``."""

    RANGES: ClassVar[dict[str, Range]] = {"neighbours": Range(0, MAX_SECTIONS - 1)}

    def __post_init__(self) -> None:
        if self.kind not in OBSERVATIONS:
            raise ValueError(f"observation.kind must be one of {', '.join(OBSERVATIONS)}; got {self.kind!r}")
        check_ranges(self, "observation")
        if self.kind == "full" and self.neighbours is not None:
            raise ValueError(f"observation.neighbours applies to kind local only, got {self.neighbours!r} with full")
        if self.kind == "local" and self.neighbours is None:
            top = MAX_SECTIONS - 1
            raise ValueError(f"observation.neighbours must be an integer in 0..{top} with kind local, got None")

    def check(self, n_sections: int) -> None:
        """ValueError unless k is in 0..n-1 for ``n_sections``."""
        if self.kind == "local" and self.neighbours > n_sections - 1:
            raise ValueError(
                f"observation.neighbours must be in 0..{n_sections - 1} for n_sections={n_sections}, "
                f"got {self.neighbours}"
            )


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the simulated arm and its task."""

    physics: PhysicsParams = field(default_factory=PhysicsParams)
    task: TaskParams = field(default_factory=TaskParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    failure: FailureParams = field(default_factory=FailureParams)
    observation: ObservationParams = field(default_factory=ObservationParams)

    def __post_init__(self) -> None:
        self.substeps  # noqa: B018 - a dt that does not divide control_dt is refused here, not in the first job
        if self.disturbance.node > self.physics.n_elements:
            raise ValueError(
                f"disturbance.node={self.disturbance.node} must be at most physics.n_elements={self.physics.n_elements}"
            )
        impulse = self.disturbance.impulse_range
        if impulse is not None and impulse[1] / self.task.control_dt > 1e7:
            raise ValueError(
                f"disturbance.impulse_range[1]={impulse[1]} N s over task.control_dt={self.task.control_dt} s "
                "is a force over 1e7 N"
            )

    def check_sections(self, n_sections: int) -> None:
        """ValueError naming the key unless an arm of ``n_sections`` sections can run in this env:
        one forcing node each, and the failed actuator among them."""
        if n_sections > self.physics.n_elements:
            raise ValueError(
                f"physics.n_elements={self.physics.n_elements} must be at least n_sections={n_sections} "
                "(one forcing node per section)"
            )
        if not self.failure.random_actuator:
            self.failure.resolve(n_sections)

    def check_scenario(self, scenario: str) -> None:
        """ValueError naming the key unless ``scenario``'s event can happen within an episode: an
        onset (``step``, or every step of ``step_range``) at or past ``task.horizon`` would run the
        scenario as nominal and record it as disturbed. Checked per scenario run, not when the
        config is built: a short horizon is fine where the scenario is not run."""
        params = {"disturbance": self.disturbance, "actuator_failure": self.failure}.get(scenario)
        if params is None:
            return
        section = "disturbance" if scenario == "disturbance" else "failure"
        key, onset = ("step_range[1]", params.step_range[1]) if params.step_range is not None else ("step", params.step)
        if onset >= self.task.horizon:
            raise ValueError(
                f"{section}.{key}={onset} is beyond the episode: task.horizon={self.task.horizon} control steps "
                f"(steps 0..{self.task.horizon - 1}), so the {scenario} scenario would run as nominal"
            )

    @property
    def varies(self) -> bool:
        """Whether any episode parameter is drawn or evolves per episode (False: the paper's task)."""
        return self.task.varies or self.disturbance.varies or self.failure.varies

    @property
    def substeps(self) -> int:
        """Integration steps per control step (control_dt / dt, which must divide exactly)."""
        ratio = self.task.control_dt / self.physics.dt
        substeps = round(ratio)
        if substeps < 1 or abs(ratio - substeps) > 1e-9 * ratio:
            raise ValueError(
                f"physics.dt={self.physics.dt} must divide task.control_dt={self.task.control_dt} "
                "into a whole number of substeps"
            )
        if substeps > MAX_SUBSTEPS:
            raise ValueError(
                f"physics.dt={self.physics.dt} makes {substeps} substeps per task.control_dt={self.task.control_dt}; "
                f"at most {MAX_SUBSTEPS}"
            )
        return substeps
