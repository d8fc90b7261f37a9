"""Typed, frozen parameter sets.

Every physical constant and task parameter of the soft arm lives here, once, with its unit.
The defaults are the values documented in ``docs/physics.md`` (physics) and the paper's
section III (task). ``config.yaml`` overrides them through :func:`from_mapping`, which
rejects unknown keys and wrong types by name. Every numeric field has a sane :class:`Range`
(in its docstring, and in the class's ``RANGES``), checked when the dataclass is built, so a
value that would overflow, exhaust memory or never finish inside a job is refused before any job.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

N_ELEMENTS = 12
"""Elements of the paper's Cosserat rod (13 nodes): the default of ``physics.n_elements``."""

MAX_SECTIONS = N_ELEMENTS
MAX_ELEMENTS = 1000
"""Most elements a rod may have (``physics.n_elements``)."""
TARGET_MODES = ("fixed", "sampled", "moving")
"""Where an episode's target comes from (``task.target_mode``): the paper's fixed point, a point
drawn per episode from the workspace family, or a point moving along a path in it."""
STARTS = ("rest", "perturbed")
"""How an episode starts (``task.start``): straight at rest (the paper's) or a random bent shape."""
SUCCESS_RULES = ("reach", "hold", "none")
"""What ends an episode as a success (``task.success``): the first step within the radius (the
paper's), ``task.hold_steps`` consecutive steps within it, or nothing (tracking)."""
SCENARIOS = ("nominal", "disturbance", "actuator_failure")
"""Scenario 1, 2 and 3 of the paper."""
ARCHS = ("ppo", "mappo", "ippo", "mappo_nomsg")
"""The learners (softarm.rl.networks): centralised PPO and distributed MAPPO, the paper's two,
and two ablations of MAPPO: IPPO (no messages, per-agent critics on o_i) and MAPPO without
messages (c_i = 0, the centralised critic kept)."""
ARCH_PAIRS = (
    ("mappo", "ppo"),
    ("mappo_nomsg", "ppo"),
    ("mappo", "mappo_nomsg"),
    ("mappo_nomsg", "ippo"),
    ("mappo", "ippo"),
)
"""The (X, Y) whose P(X beats Y) the reports give when both are in the grid: the paper's comparison;
the decentralised actors on per-agent rewards (without messages); the message channel; the
centralised critic (docs/interpretation.md); and messages and critic at once."""
PAPER_ARCHS = ("ppo", "mappo")
"""The paper's two learners: the default grid, and the learners the benchmarks project the paper's workflow for."""
BASELINES = ("random", "scripted")
"""The baseline policies (softarm.evaluation.policies)."""
OBSERVATIONS = ("full", "local")
"""What agent i of a per-agent learner observes (:class:`ObservationParams`, docs/interpretation.md)."""
SEED_MAX = 2**32 - 1
"""Largest seed of a training or an evaluation (what ``numpy.random.seed`` takes)."""
MAX_STEPS = 1_000_000
"""Largest episode horizon, and the last control step a disturbance or failure may start at."""
MAX_SUBSTEPS = 100_000
"""Largest number of integration steps per control step (``task.control_dt / physics.dt``)."""


def _number(value: float) -> str:
    """``value`` as a range names it: 100, 0.5, 1e6, 1e-9."""
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value == int(value) and abs(value) < 1e5:
        return str(int(value))
    if 1e-3 <= abs(value) < 1e5:
        return f"{value:g}"
    mantissa, exponent = f"{value:e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


@dataclass(frozen=True)
class Range:
    """The sane values of a numeric config field: ``low`` to ``high``, both finite.

    Generous, so that no study is refused, but finite, so that a value that would overflow, take
    all memory or never end inside a job (``f_max: 1e308``, ``actor_hidden: 1e9``) is refused
    when the config is read, naming the key.
    """

    low: float
    high: float
    open_low: bool = False
    """``low`` itself excluded (a length, a step size: > 0)."""
    unbounded: bool = False
    """-inf and inf are accepted too (a bound that may be absent, ``train.log_std_min``)."""

    def text(self, integer: bool = False) -> str:
        """``1..8192`` for an integer field, ``(0, 100]`` for a number."""
        if integer:
            return f"{int(self.low)}..{int(self.high)}"
        bounds = f"{'(' if self.open_low else '['}{_number(self.low)}, {_number(self.high)}]"
        return f"{bounds} or +-inf" if self.unbounded else bounds

    def check(self, key: str, value: Any, integer: bool = False) -> None:
        """ValueError naming ``key`` unless ``value`` is a number (an integer if ``integer``) in the range."""
        kind = "an integer in" if integer else "a number in"
        if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
            raise ValueError(f"{key} must be {kind} {self.text(integer)}, got {value!r}")
        if self.unbounded and isinstance(value, float) and math.isinf(value):
            return
        above = value > self.low if self.open_low else value >= self.low
        finite = isinstance(value, int) or math.isfinite(value)  # an int of any size compares exactly
        if not (finite and above and value <= self.high):
            raise ValueError(f"{key} must be {kind if integer else 'in'} {self.text(integer)}, got {value!r}")


def check_choices(obj: Any, prefix: str, choices: Mapping[str, tuple[str, ...]]) -> None:
    """ValueError naming ``prefix.field`` unless each field of ``choices`` holds one of its names."""
    for name, names in choices.items():
        if getattr(obj, name) not in names:
            raise ValueError(f"{prefix}.{name} must be one of {', '.join(names)}; got {getattr(obj, name)!r}")


def check_interval(key: str, pair: tuple[float, float] | None) -> None:
    """ValueError naming ``key`` unless ``pair`` is None or [low, high] with low <= high."""
    if pair is not None and not pair[0] <= pair[1]:
        raise ValueError(f"{key} must be [low, high] with low <= high, got {list(pair)}")


def check_ranges(obj: Any, prefix: str) -> None:
    """Check every field of the dataclass ``obj`` named in its ``RANGES`` (each element of a tuple;
    None passes where the field is optional); ValueError names ``prefix.field``."""
    hints = typing.get_type_hints(type(obj))
    for name, bounds in type(obj).RANGES.items():
        value, hint = getattr(obj, name), hints[name]
        if value is None and type(None) in typing.get_args(hint):
            continue
        if isinstance(value, tuple):
            for i, element in enumerate(value):
                bounds.check(f"{prefix}.{name}[{i}]", element)
        else:
            bounds.check(f"{prefix}.{name}", value, integer=int in (hint, *typing.get_args(hint)))


@dataclass(frozen=True)
class PhysicsParams:
    """Material, geometry and integration constants of the rod (SI units).

    The rod lies along +x from the origin at rest, clamped at the base; gravity is off
    (a neutrally buoyant, octopus-like arm), so the rest shape is straight.
    """

    length: float = 1.0
    """Rest length L of the rod [m]; in (0, 100]."""
    radius: float = 0.05
    """Uniform cross-section radius [m]; in (0, 10]."""
    density: float = 1000.0
    """Mass density [kg/m^3] (water-like silicone); in (0, 1e5]."""
    youngs_modulus: float = 1.0e6
    """Young's modulus E [Pa]; in (0, 1e13]."""
    shear_modulus: float = 1.0e6 / 3.0
    """Shear modulus G [Pa]; E / (2 (1 + nu)) with Poisson ratio nu = 0.5 (incompressible); in (0, 1e13]."""
    damping: float = 4.0
    """Uniform analytical linear damping constant [1/s] on linear and angular velocities; in [0, 1e6]."""
    gravity: float = 0.0
    """Gravitational acceleration along -z [m/s^2]; 0 disables gravity; in [-1000, 1000]."""
    dt: float = 5.0e-4
    """Integration time step [s]; chosen by the convergence study in docs/physics.md; in (0, 1], and
    at most MAX_SUBSTEPS of them per control step."""
    n_elements: int = N_ELEMENTS
    """Elements of the rod (n_elements + 1 nodes; the paper's 12); at least the n of every cell, and a
    finer rod needs a smaller dt (docs/physics.md, spatial convergence); in 1..1000."""

    RANGES: ClassVar[dict[str, Range]] = {
        "length": Range(0, 100, open_low=True),
        "radius": Range(0, 10, open_low=True),
        "density": Range(0, 1e5, open_low=True),
        "youngs_modulus": Range(0, 1e13, open_low=True),
        "shear_modulus": Range(0, 1e13, open_low=True),
        "damping": Range(0, 1e6),
        "gravity": Range(-1e3, 1e3),
        "dt": Range(0, 1, open_low=True),
        "n_elements": Range(1, MAX_ELEMENTS),
    }

    def __post_init__(self) -> None:
        check_ranges(self, "physics")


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
    """What agent i of ``mappo``, ``mappo_nomsg`` and ``ippo`` observes (softarm.envs.core).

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


T = TypeVar("T")


def _coerce(value: Any, annotation: Any, key: str) -> Any:
    """Check ``value`` against a field annotation (the few kinds used above) and convert it."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(annotation)
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _coerce(value, inner, key)
    if origin is tuple:
        args = typing.get_args(annotation)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise ValueError(f"{key} must be a list of {len(args)} numbers, got {value!r}")
        return tuple(_coerce(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{key} must be a number, got {value!r}")
        try:
            return float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise ValueError(f"{key} must be a number, got an integer of {len(str(value))} digits") from None
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{key} must be an integer, got {value!r}")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{key} must be true or false, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ValueError(f"{key} must be a string, got {value!r}")
        return value
    if dataclasses.is_dataclass(annotation):
        return from_mapping(annotation, value, prefix=key)
    raise TypeError(f"unsupported annotation {annotation!r} for {key}")


def from_mapping(cls: type[T], values: Mapping[str, Any] | None, prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from defaults overridden by ``values``.

    Unknown keys and wrongly typed values raise ``ValueError`` naming the dotted key.
    """
    if values is None:
        return cls()
    if not isinstance(values, Mapping):
        raise ValueError(f"{prefix or cls.__name__} must be a mapping, got {values!r}")
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        where = f"{prefix}." if prefix else ""
        raise ValueError(f"unknown key {where}{unknown[0]!s} (allowed: {', '.join(sorted(known))})")
    kwargs = {
        name: _coerce(value, hints[name], f"{prefix}.{name}" if prefix else name) for name, value in values.items()
    }
    try:
        return cls(**kwargs)
    except ValueError as err:  # "task.f_max must be ..." of the section env.task: named in full
        outer, _, own = prefix.rpartition(".")
        if outer and str(err).startswith(f"{own}."):
            raise ValueError(f"{outer}.{err}") from None
        raise


def to_dict(obj: Any) -> dict[str, Any]:
    """Plain nested dict (tuples as lists) of a config dataclass, for YAML, MLflow and hashing."""

    def plain(v: Any) -> Any:
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return plain(dataclasses.asdict(obj))
