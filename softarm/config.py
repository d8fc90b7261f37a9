"""Typed, frozen parameter sets.

Every physical constant and task parameter of the soft arm lives here, once, with its unit.
The defaults are the values documented in ``docs/physics.md`` (physics) and the paper's
section III (task). ``config.yaml`` overrides them through :func:`from_mapping`, which
rejects unknown keys and wrong types by name.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

N_ELEMENTS = 12
"""Elements of the Cosserat rod (13 nodes); fixed by the paper."""

MAX_SECTIONS = N_ELEMENTS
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


@dataclass(frozen=True)
class PhysicsParams:
    """Material, geometry and integration constants of the rod (SI units).

    The rod lies along +x from the origin at rest, clamped at the base; gravity is off
    (a neutrally buoyant, octopus-like arm), so the rest shape is straight.
    """

    length: float = 1.0
    """Rest length L of the rod [m]."""
    radius: float = 0.05
    """Uniform cross-section radius [m]."""
    density: float = 1000.0
    """Mass density [kg/m^3] (water-like silicone)."""
    youngs_modulus: float = 1.0e6
    """Young's modulus E [Pa]."""
    shear_modulus: float = 1.0e6 / 3.0
    """Shear modulus G [Pa]; E / (2 (1 + nu)) with Poisson ratio nu = 0.5 (incompressible)."""
    damping: float = 4.0
    """Uniform analytical linear damping constant [1/s] on linear and angular velocities."""
    gravity: float = 0.0
    """Gravitational acceleration along -z [m/s^2]; 0 disables gravity."""
    dt: float = 5.0e-4
    """Integration time step [s]; chosen by the convergence study in docs/physics.md."""

    def __post_init__(self) -> None:
        for name in ("length", "radius", "density", "youngs_modulus", "shear_modulus", "dt"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"physics.{name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"physics.damping must be a finite number >= 0, got {self.damping!r}")
        if not math.isfinite(self.gravity):
            raise ValueError(f"physics.gravity must be finite, got {self.gravity!r}")


@dataclass(frozen=True)
class TaskParams:
    """The reaching task of the paper (section II.D and III)."""

    control_dt: float = 2.0e-3
    """Duration of one control step [s] (paper: 2e-3 s)."""
    horizon: int = 1000
    """Control steps before truncation."""
    f_max: float = 15.0
    """Bound on each force component at a forcing point [N] (paper: 15 N)."""
    success_radius: float = 0.03
    """Tip-to-target distance that ends an episode as a success [m] (paper: 0.03 m)."""
    target: tuple[float, float, float] = (0.8415, 0.3251, 0.3251)
    """Fixed target g [m]: the tip of a 1-rad circular arc of length L, tilted 45 deg out of plane."""
    lambda_d: float = 10.0
    """Weight of the distance improvement in the reward (paper: 10)."""
    lambda_a: float = 1.0e-3
    """Weight of the effort cost in the reward (paper: 1e-3)."""
    blowup_distance: float = 10.0
    """A node farther than this from the base [m] counts as a numerical blow-up (unstable)."""

    def __post_init__(self) -> None:
        for name in ("control_dt", "f_max", "success_radius", "lambda_d", "blowup_distance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"task.{name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.lambda_a) and self.lambda_a >= 0):
            raise ValueError(f"task.lambda_a must be a finite number >= 0, got {self.lambda_a!r}")
        if not (isinstance(self.horizon, int) and self.horizon >= 1):
            raise ValueError(f"task.horizon must be an integer >= 1, got {self.horizon!r}")
        if len(self.target) != 3 or not all(math.isfinite(x) for x in self.target):
            raise ValueError(f"task.target must be three finite numbers, got {self.target!r}")


@dataclass(frozen=True)
class DisturbanceParams:
    """Scenario 2: an impulse at the mid-span node (node 6 of 0..12)."""

    step: int = 30
    """Control step (0-based, within the episode) during which the impulse acts."""
    force: tuple[float, float, float] = (0.0, -707.1, -707.1)
    """Force held for that one control step [N], 1000 N away from the target; impulse = force * control_dt (2 N s)."""
    node: int = N_ELEMENTS // 2
    """Node that receives the impulse (mid-span)."""

    def __post_init__(self) -> None:
        if not (isinstance(self.step, int) and self.step >= 0):
            raise ValueError(f"disturbance.step must be an integer >= 0, got {self.step!r}")
        if len(self.force) != 3 or not all(math.isfinite(x) for x in self.force):
            raise ValueError(f"disturbance.force must be three finite numbers, got {self.force!r}")
        if not (isinstance(self.node, int) and 1 <= self.node <= N_ELEMENTS):
            raise ValueError(f"disturbance.node must be in 1..{N_ELEMENTS}, got {self.node!r}")


@dataclass(frozen=True)
class FailureParams:
    """Scenario 3: one actuator outputs zero force from ``step`` to the end of the episode."""

    actuator: int | None = None
    """Index 0..n-1 of the failed actuator; None picks the middle one, (n - 1) // 2."""
    step: int = 0
    """Control step from which the actuator is dead."""

    def __post_init__(self) -> None:
        if self.actuator is not None and not (isinstance(self.actuator, int) and self.actuator >= 0):
            raise ValueError(f"failure.actuator must be an integer >= 0 or null, got {self.actuator!r}")
        if not (isinstance(self.step, int) and self.step >= 0):
            raise ValueError(f"failure.step must be an integer >= 0, got {self.step!r}")

    def resolve(self, n_sections: int) -> int:
        actuator = (n_sections - 1) // 2 if self.actuator is None else self.actuator
        if not 0 <= actuator < n_sections:
            raise ValueError(
                f"failure.actuator must be in 0..{n_sections - 1} for n_sections={n_sections}, got {actuator}"
            )
        return actuator


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the simulated arm and its task."""

    physics: PhysicsParams = field(default_factory=PhysicsParams)
    task: TaskParams = field(default_factory=TaskParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    failure: FailureParams = field(default_factory=FailureParams)

    def __post_init__(self) -> None:
        self.substeps  # noqa: B018 - a dt that does not divide control_dt is refused here, not in the first job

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
        return float(value)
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
    return cls(**kwargs)


def to_dict(obj: Any) -> dict[str, Any]:
    """Plain nested dict (tuples as lists) of a config dataclass, for YAML, MLflow and hashing."""

    def plain(v: Any) -> Any:
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return plain(dataclasses.asdict(obj))
