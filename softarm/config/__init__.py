"""The study's configuration: typed, frozen parameter sets and the names they choose among.

- :mod:`~softarm.config.names`: the scenarios, learners, baselines and task options, and the
  limits of every value (each stated once);
- :mod:`~softarm.config.physics`: the rod's material, geometry and integration constants
  (:class:`PhysicsParams`), each once, with its unit;
- :mod:`~softarm.config.env`: the task, its scenarios and the agents' observation, composed with
  the physics in :class:`EnvConfig`;
- :mod:`~softarm.config.fields`: the checks of their fields (:class:`Range`) and their passage
  from and to the plain mappings of ``config.yaml`` (:func:`from_mapping`, :func:`to_dict`).

Every name is imported from here.
"""

from softarm.config.env import DisturbanceParams, EnvConfig, FailureParams, ObservationParams, TaskParams
from softarm.config.fields import Range, check_choices, check_interval, check_ranges, from_mapping, to_dict
from softarm.config.names import (
    ARCH_PAIRS,
    ARCH_VARIANTS,
    ARCHS,
    BASELINES,
    MAX_ELEMENTS,
    MAX_SECTIONS,
    MAX_STEPS,
    MAX_SUBSTEPS,
    N_ELEMENTS,
    OBSERVATIONS,
    PAPER_ARCHS,
    PROVENANCE_KEYS,
    SCENARIOS,
    SEED_MAX,
    STARTS,
    SUCCESS_RULES,
    TARGET_MODES,
    base_arch,
)
from softarm.config.physics import PhysicsParams

__all__ = [
    "ARCHS",
    "ARCH_PAIRS",
    "ARCH_VARIANTS",
    "BASELINES",
    "MAX_ELEMENTS",
    "MAX_SECTIONS",
    "MAX_STEPS",
    "MAX_SUBSTEPS",
    "N_ELEMENTS",
    "OBSERVATIONS",
    "PAPER_ARCHS",
    "PROVENANCE_KEYS",
    "SCENARIOS",
    "SEED_MAX",
    "STARTS",
    "SUCCESS_RULES",
    "TARGET_MODES",
    "DisturbanceParams",
    "EnvConfig",
    "FailureParams",
    "ObservationParams",
    "PhysicsParams",
    "Range",
    "TaskParams",
    "base_arch",
    "check_choices",
    "check_interval",
    "check_ranges",
    "from_mapping",
    "to_dict",
]
