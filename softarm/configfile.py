"""Reading the project's ``config.yaml``.

The file has one section per concern; each command takes the sections it needs and turns
them into frozen dataclasses (``from_mapping`` rejects unknown keys by name):

- ``env``: overrides of :class:`softarm.config.EnvConfig` (physics, task, disturbance, failure);
- ``train``: overrides of the PPO/MAPPO hyperparameters (``softarm.rl``);
- ``budgets``: the presets ``smoke``, ``default``, ``paper`` (``train`` and ``evaluate`` parts);
- ``budget``, ``grid``, ``tracking``: read by the workflow.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from softarm.config import EnvConfig, from_mapping


def load_config(path: str | Path | None) -> dict[str, Any]:
    """The YAML mapping in ``path``; an empty mapping for None."""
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
    return data


def env_config(config: dict[str, Any]) -> EnvConfig:
    """The :class:`EnvConfig` of a loaded config mapping (its ``env`` section)."""
    return from_mapping(EnvConfig, config.get("env"), prefix="env")
