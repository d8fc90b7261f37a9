"""Frozen config dataclasses and their YAML overrides."""

import pytest

from softarm.config import EnvConfig, PhysicsParams, from_mapping, to_dict
from softarm.configfile import env_config, load_config


def test_defaults_are_the_paper_task():
    config = EnvConfig()
    assert config.task.control_dt == 2e-3
    assert config.task.f_max == 15.0
    assert config.task.success_radius == 0.03
    assert config.task.horizon == 1000
    assert (config.task.lambda_d, config.task.lambda_a) == (10.0, 1e-3)
    assert config.substeps == round(config.task.control_dt / config.physics.dt)


def test_overrides_are_typed_and_nested():
    config = from_mapping(EnvConfig, {"physics": {"damping": 2}, "task": {"target": [0.5, 0.5, 0.0]}})
    assert config.physics.damping == 2.0 and isinstance(config.physics.damping, float)
    assert config.task.target == (0.5, 0.5, 0.0)
    assert config.physics.length == PhysicsParams().length


@pytest.mark.parametrize(
    "values, key",
    [
        ({"physics": {"lenght": 1.0}}, "env.physics.lenght"),
        ({"physics": {"length": "long"}}, "env.physics.length"),
        ({"task": {"horizon": 10.5}}, "env.task.horizon"),
        ({"task": {"target": [1, 2]}}, "env.task.target"),
        ({"failure": {"actuator": "x"}}, "env.failure.actuator"),
        ({"physiks": {}}, "env.physiks"),
    ],
)
def test_bad_overrides_name_the_key(values, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        env_config({"env": values})


def test_to_dict_round_trips():
    config = EnvConfig()
    assert from_mapping(EnvConfig, to_dict(config)) == config


def test_load_config_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.yaml"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("env: [unclosed\n")
    with pytest.raises(ValueError, match="bad.yaml"):
        load_config(bad)
