"""The workflow's check of its whole config, made once before any job (``workflow/rules/common.smk``).

It sits above the modules whose sections it checks (:mod:`softarm.configfile` for ``env``,
:mod:`softarm.rl.hparams` for ``train``, :mod:`softarm.budgets`), so that none of those imports upwards.
"""

from __future__ import annotations

from typing import Any

from softarm.budgets import PRESETS, resolve_preset
from softarm.config import ARCHS, BASELINES, SCENARIOS
from softarm.configfile import env_config
from softarm.rl.hparams import arch_hparams, resolve_hparams


def validate_workflow_config(config: dict[str, Any]) -> None:
    """Every check a job of the workflow would make of ``config``, made once before any job.

    The schema has checked the structure; here softarm checks the names of the grid against its
    own, and its typed parameter sets check the env, train and budget values and their cross-field
    rules (``physics.dt`` divides ``task.control_dt``; ``failure.actuator`` names an actuator,
    ``physics.n_elements`` has a forcing node and ``observation.neighbours`` is at most n - 1, for
    every n of ``grid.n``; a scenario's onset within ``task.horizon`` for every scenario of
    ``grid.scenarios``; the task family's ranges; a reward variant of ``grid.archs`` and
    ``train.reward`` agree).
    ValueError names the key.
    """
    for key, names in (("archs", ARCHS), ("scenarios", SCENARIOS), ("baselines", BASELINES)):
        unknown = [name for name in config["grid"].get(key, ()) if name not in names]
        if unknown:
            raise ValueError(f"grid.{key} must hold only {', '.join(names)}; got {unknown[0]!r}")
    env = env_config(config)
    for n in config["grid"]["n"]:
        try:
            env.check_sections(n)
            env.observation.check(n)
        except ValueError as err:
            raise ValueError(f"env.{err} (n = {n} is in grid.n)") from None
    for scenario in config["grid"].get("scenarios", ()):
        try:
            env.check_scenario(scenario)
        except ValueError as err:
            raise ValueError(f"env.{err} (grid.scenarios holds {scenario})") from None
    hparams = resolve_hparams(config)
    for arch in config["grid"].get("archs", ()):
        arch_hparams(arch, hparams)
    resolve_preset(config, config["budget"])
    for name in config.get("budgets") or {}:
        if name not in PRESETS:
            raise ValueError(f"budgets.{name} is not a budget preset (one of {', '.join(PRESETS)})")
        resolve_preset(config, name)
