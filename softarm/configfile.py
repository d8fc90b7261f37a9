"""Reading the project's ``config.yaml``.

The file has one section per concern; each command takes the sections it needs and turns
them into frozen dataclasses (``from_mapping`` rejects unknown keys by name):

- ``env``: overrides of :class:`softarm.config.EnvConfig` (physics, task, disturbance, failure);
- ``train``: overrides of the PPO/MAPPO hyperparameters (``softarm.rl``);
- ``budgets``: overrides of the presets ``smoke``, ``default``, ``paper`` (:mod:`softarm.budgets`);
- ``budget``, ``grid``, ``tracking``: read by the workflow.

Numbers are read as a person writes them: PyYAML follows YAML 1.1, where ``2.0e6`` and ``1e-3``
are strings (it wants ``2.0e+6``), and Snakemake's ``--config 'env={...}'`` gives every nested
value as a string; :func:`resolve_scalars` reads those as the numbers, booleans and nulls of
YAML 1.2. ``1e3`` (an exponent, no fraction, a whole number) is the integer 1000, so it serves
for counts such as ``budgets.paper.train.updates``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import yaml

from softarm.config import EnvConfig, from_mapping

SECTIONS = (
    "budget",
    "grid",
    "env",
    "train",
    "budgets",
    "evaluation",
    "tracking",
    "checkpoint_minutes",
    "from_lake",
    "report",
)
"""The top-level keys of ``config.yaml`` (workflow/schemas/config.schema.yaml describes each)."""
_INT = re.compile(r"[-+]?[0-9][0-9_]*")
_FLOAT = re.compile(r"[-+]?(\.[0-9]+|[0-9][0-9_]*(\.[0-9_]*)?)([eE][-+]?[0-9]+)?")
_SPECIAL = {
    **dict.fromkeys(("true", "True", "TRUE"), True),
    **dict.fromkeys(("false", "False", "FALSE"), False),
    **dict.fromkeys(("null", "Null", "NULL", "~"), None),
    **dict.fromkeys((".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF"), math.inf),
    **dict.fromkeys(("-.inf", "-.Inf", "-.INF"), -math.inf),
    **dict.fromkeys((".nan", ".NaN", ".NAN"), math.nan),
}


def resolve_scalar(text: str) -> Any:
    """``text`` as the YAML 1.2 number, boolean or null it spells, else ``text`` itself."""
    if text in _SPECIAL:
        return _SPECIAL[text]
    try:
        if _INT.fullmatch(text):
            return int(text)
        if _FLOAT.fullmatch(text):
            value = float(text)
            if "." not in text and value.is_integer():
                return int(value)
            return value
    except ValueError:  # a misplaced underscore, "1__0": left a string, so the key's check names it
        pass
    return text


def resolve_scalars(data: Any) -> Any:
    """``data`` with :func:`resolve_scalar` applied to every string value of its mappings and lists."""
    if isinstance(data, dict):
        return {key: resolve_scalars(value) for key, value in data.items()}
    if isinstance(data, list):
        return [resolve_scalars(value) for value in data]
    return resolve_scalar(data) if isinstance(data, str) else data


def load_config(path: str | Path | None) -> dict[str, Any]:
    """The YAML mapping in ``path`` (numbers as :func:`resolve_scalars` reads them); an empty mapping for None.
    Its top-level keys must be among SECTIONS."""
    if path is None:
        return {}
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file {path} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ValueError(f"config file {path} is not valid YAML: {err}".splitlines()[0]) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"config file {path} must hold a mapping at top level")
    unknown = sorted(set(data) - set(SECTIONS), key=str)
    if unknown:
        # A misplaced key (``precision: bf16`` outside ``train:``) would otherwise be ignored.
        raise ValueError(f"config file {path}: unknown top-level key {unknown[0]!r} (allowed: {', '.join(SECTIONS)})")
    return resolve_scalars(data)


def env_config(config: dict[str, Any]) -> EnvConfig:
    """The :class:`EnvConfig` of a loaded config mapping (its ``env`` section)."""
    return from_mapping(EnvConfig, config.get("env"), prefix="env")


def validate_workflow_config(config: dict[str, Any]) -> None:
    """Every check a job of the workflow would make of ``config``, made once before any job.

    The schema has checked the structure; here softarm checks the names of the grid against its
    own, and its typed parameter sets check the env, train and budget values and their cross-field
    rules (``physics.dt`` divides ``task.control_dt``; ``failure.actuator`` names an actuator of every
    n of ``grid.n``).
    ValueError names the key.
    """
    from softarm.budgets import PRESETS, resolve_preset
    from softarm.config import ARCHS, BASELINES, SCENARIOS
    from softarm.rl.hparams import resolve_hparams

    for key, names in (("archs", ARCHS), ("scenarios", SCENARIOS), ("baselines", BASELINES)):
        unknown = [name for name in config["grid"].get(key, ()) if name not in names]
        if unknown:
            raise ValueError(f"grid.{key} must hold only {', '.join(names)}; got {unknown[0]!r}")
    env = env_config(config)
    for n in config["grid"]["n"]:
        try:
            env.failure.resolve(n)
        except ValueError as err:
            raise ValueError(f"env.{err} (n = {n} is in grid.n)") from None
    resolve_hparams(config)
    resolve_preset(config, config["budget"])
    for name in config.get("budgets") or {}:
        if name not in PRESETS:
            raise ValueError(f"budgets.{name} is not a budget preset (one of {', '.join(PRESETS)})")
        resolve_preset(config, name)
