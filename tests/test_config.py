"""Frozen config dataclasses and their YAML overrides."""

import copy
import math
from pathlib import Path

import pytest
import yaml

from softarm.config import EnvConfig, ObservationParams, PhysicsParams, from_mapping, to_dict
from softarm.configcheck import validate_workflow_config
from softarm.configfile import (
    SECTIONS,
    env_config,
    load_config,
    resolve_scalar,
    resolve_scalars,
)

ROOT = Path(__file__).resolve().parents[1]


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


def test_load_config_refuses_a_key_outside_every_section(tmp_path):
    misplaced = tmp_path / "misplaced.yaml"
    misplaced.write_text("train: {ent_coef: 0.02}\nprecision: bf16\n")
    with pytest.raises(ValueError, match=r"misplaced.yaml: unknown top-level key 'precision' \(allowed: budget, grid"):
        load_config(misplaced)


def test_sections_are_the_workflow_schemas_top_level_keys():
    schema = yaml.safe_load((ROOT / "workflow/schemas/config.schema.yaml").read_text())
    assert set(SECTIONS) == set(schema["properties"])


@pytest.mark.parametrize(
    "text, value",
    [
        ("2.0e6", 2.0e6),
        ("1e-3", 1e-3),
        ("-4.5E+2", -450.0),
        (".5", 0.5),
        ("1e3", 1000),
        ("10", 10),
        ("1_000", 1000),
        ("true", True),
        ("False", False),
        ("null", None),
        ("~", None),
        (".inf", math.inf),
        ("ppo", "ppo"),
        ("1__0", "1__0"),
        ("2e", "2e"),
        ("sqlite:///mlflow.db", "sqlite:///mlflow.db"),
    ],
)
def test_resolve_scalar_reads_numbers_as_written(text, value):
    got = resolve_scalar(text)
    assert got == value and type(got) is type(value)


def test_scientific_notation_in_a_config_file(tmp_path):
    from softarm.budgets import resolve_preset
    from softarm.rl.hparams import resolve_hparams

    path = tmp_path / "config.yaml"
    path.write_text(
        "env: {physics: {youngs_modulus: 2.0e6, dt: 2.5e-4}, task: {horizon: 1e3}}\n"
        "train: {actor_lr: 3e-4, minibatch_size: 4e3}\n"
        "budgets: {smoke: {train: {updates: 1e1}}}\n"
    )
    assert yaml.safe_load(path.read_text())["env"]["physics"]["youngs_modulus"] == "2.0e6"  # what PyYAML does
    config = load_config(path)
    env = env_config(config)
    assert (env.physics.youngs_modulus, env.physics.dt, env.task.horizon, env.substeps) == (2.0e6, 2.5e-4, 1000, 8)
    hparams = resolve_hparams(config)
    assert (hparams.actor_lr, hparams.minibatch_size) == (3e-4, 4000)
    assert resolve_preset(config, "smoke").train.updates == 10


def test_a_fraction_is_not_an_integer():
    with pytest.raises(ValueError, match=r"env\.task\.horizon must be an integer, got 2500\.0"):
        env_config(resolve_scalars({"env": {"task": {"horizon": "2.5e3"}}}))


def test_dt_must_divide_control_dt_when_the_config_is_built():
    with pytest.raises(ValueError, match=r"physics\.dt=0\.0003 must divide task\.control_dt=0\.002"):
        env_config({"env": {"physics": {"dt": 3.0e-4}}})


WORKFLOW = {"budget": "smoke", "grid": {"n": [8, 2]}}


def test_workflow_config_checks_the_actuator_for_every_n():
    validate_workflow_config({**WORKFLOW, "env": {"failure": {"actuator": 1}}})
    with pytest.raises(
        ValueError, match=r"^env\.failure\.actuator must be in 0\.\.1 .* got 5 \(n = 2 is in grid\.n\)$"
    ):
        validate_workflow_config({**WORKFLOW, "env": {"failure": {"actuator": 5}}})


@pytest.mark.parametrize(
    "config, key",
    [
        ({"env": {"physics": {"dt": 3.0e-4}}}, "physics.dt"),
        ({"train": {"gamma": 1.5}}, "train.gamma"),
        ({"budgets": {"smoke": {"train": {"updates": 0}}}}, "budget.updates"),
    ],
)
def test_workflow_config_checks_env_train_and_budget(config, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        validate_workflow_config({**WORKFLOW, **config})


@pytest.mark.parametrize(
    "config, message",
    [
        (
            {"grid": {"n": [2], "archs": ["ppo", "sac"]}},
            "grid.archs must hold only ppo, mappo, ippo, mappo_nomsg, ppo_shaped, mappo_team; got 'sac'",
        ),
        ({"grid": {"n": [2], "baselines": ["oracle"]}}, "grid.baselines must hold only random, scripted; got 'oracle'"),
        ({"budgets": {"tiny": {}}}, "budgets.tiny is not a budget preset (one of smoke, default, paper)"),
        ({"budget": "tiny"}, "budget must be one of smoke, default, paper; got 'tiny'"),
    ],
)
def test_workflow_config_checks_names_against_softarm(config, message):
    with pytest.raises(ValueError) as err:
        validate_workflow_config({**WORKFLOW, **config})
    assert str(err.value) == message


OVERRIDES = sorted((ROOT / "workflow/overrides").glob("*.yaml"))


@pytest.mark.parametrize("override", OVERRIDES, ids=lambda p: p.stem)
def test_every_shipped_override_is_a_valid_workflow_config(override):
    from snakemake.utils import update_config, validate

    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    update_config(config, load_config(override))
    validate(config, schema=str(ROOT / "workflow/schemas/config.schema.yaml"))
    validate_workflow_config(config)


@pytest.mark.parametrize(
    "stem, key, value",
    [
        ("stagger", "stagger_arms", True),
        ("log_std_max", "log_std_max", 0.0),
        ("entropy_per_dim", "entropy", "per_dim"),
        ("entropy_squashed", "entropy", "squashed"),
    ],
)
def test_a_remedy_override_changes_one_train_key_of_the_ablation_grid(stem, key, value):
    """Its base is the ablation grid's ppo/mappo cells: same budget, precision, scenarios, seeds."""
    ablation = load_config(ROOT / "workflow/overrides/ablation.yaml")
    remedy = load_config(ROOT / f"workflow/overrides/{stem}.yaml")
    assert remedy["train"] == {**ablation["train"], key: value}
    assert remedy.get("budgets") == ablation.get("budgets") and "budget" not in remedy
    grid, base = remedy["grid"], ablation["grid"]
    assert set(grid["archs"]) == {"ppo", "mappo"} <= set(base["archs"])
    assert set(grid["n"]) <= set(base["n"]) and set(grid["seeds"]) <= set(base["seeds"])
    assert grid["scenarios"] == base["scenarios"]


def _field_docstrings(cls) -> dict[str, str]:
    """The docstring under each field of the dataclass ``cls`` in its source."""
    import ast
    import inspect
    import itertools
    import textwrap

    body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body
    return {
        node.target.id: " ".join(after.value.value.split())
        for node, after in itertools.pairwise(body)
        if isinstance(node, ast.AnnAssign) and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
    }


def _config_classes():
    from softarm.budgets import EvalBudget, TrainBudget
    from softarm.config import DisturbanceParams, FailureParams, TaskParams
    from softarm.rl.hparams import Hyperparams

    return [
        PhysicsParams,
        TaskParams,
        DisturbanceParams,
        FailureParams,
        ObservationParams,
        Hyperparams,
        TrainBudget,
        EvalBudget,
    ]


@pytest.mark.parametrize("cls", _config_classes(), ids=lambda c: c.__name__)
def test_every_numeric_field_has_a_finite_range_named_in_its_docstring(cls):
    import dataclasses
    import typing

    hints, docs = typing.get_type_hints(cls), _field_docstrings(cls)
    for field in dataclasses.fields(cls):
        kinds = {hints[field.name], *typing.get_args(hints[field.name])}
        if not kinds & {int, float}:
            continue
        bounds = cls.RANGES[field.name]
        assert math.isfinite(bounds.low) and math.isfinite(bounds.high), field.name
        text = bounds.text(integer=int in kinds).removesuffix(" or +-inf")
        assert f"in {text}" in docs[field.name], (field.name, text, docs[field.name])
    assert set(cls.RANGES) <= {f.name for f in dataclasses.fields(cls)}


def test_the_schemas_maxima_are_softarms():
    from softarm.budgets import MAX_COUNT, EvalBudget, TrainBudget
    from softarm.config import SEED_MAX

    schema = yaml.safe_load((ROOT / "workflow/schemas/config.schema.yaml").read_text())
    definitions = schema["definitions"]
    assert definitions["count"]["maximum"] == MAX_COUNT and definitions["seed"]["maximum"] == SEED_MAX
    for name, cls in (("train_budget", TrainBudget), ("eval_budget", EvalBudget)):
        for key, prop in definitions[name]["properties"].items():
            assert prop.get("maximum", MAX_COUNT) == cls.RANGES[key].high, key
            assert cls.RANGES[key].low == 1
    assert schema["properties"]["grid"]["properties"]["seeds"]["items"] == {"$ref": "#/definitions/seed"}
    assert schema["properties"]["evaluation"]["properties"]["seed"]["$ref"] == "#/definitions/seed"


@pytest.mark.parametrize(
    "values, message",
    [
        ({"task": {"f_max": 1e308}}, "env.task.f_max"),
        ({"task": {"horizon": 10**7}}, "task.horizon must be an integer in 1..1000000, got 10000000"),
        ({"physics": {"length": 0.0}}, "physics.length must be in (0, 100], got 0.0"),
        ({"disturbance": {"force": [0, 0, -1e9]}}, "disturbance.force[2] must be in [-1e7, 1e7], got -1000000000.0"),
        ({"failure": {"actuator": 12}}, "failure.actuator must be an integer in 0..11, got 12"),
        ({"failure": {"step": -1}}, "failure.step must be an integer in 0..1000000, got -1"),
    ],
)
def test_values_out_of_range_are_refused_by_name(values, message):
    with pytest.raises(ValueError) as err:
        env_config({"env": values})
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    "observation, message",
    [
        ({"kind": "partial"}, r"^env\.observation\.kind must be one of full, local; got 'partial'$"),
        ({"kind": "local"}, r"^env\.observation\.neighbours must be an integer in 0\.\.11 with kind local, got None$"),
        ({"kind": "local", "neighbours": -1}, r"^env\.observation\.neighbours must be an integer in 0\.\.11, got -1$"),
        ({"kind": "local", "neighbours": 12}, r"^env\.observation\.neighbours must be an integer in 0\.\.11, got 12$"),
        ({"kind": "local", "neighbours": 1.5}, r"^env\.observation\.neighbours must be an integer, got 1\.5$"),
        ({"neighbours": 1}, r"^env\.observation\.neighbours applies to kind local only, got 1 with full$"),
        ({"kind": "local", "k": 1}, r"^unknown key env\.observation\.k \(allowed: kind, neighbours\)$"),
    ],
)
def test_observation_options_are_refused_by_key(observation, message):
    with pytest.raises(ValueError, match=message):
        env_config({"env": {"observation": observation}})


def test_observation_defaults_to_full_and_round_trips():
    assert env_config({}).observation == ObservationParams() == ObservationParams(kind="full", neighbours=None)
    local = env_config({"env": {"observation": {"kind": "local", "neighbours": 2}}})
    assert (local.observation.kind, local.observation.neighbours) == ("local", 2)
    assert from_mapping(EnvConfig, to_dict(local)) == local


def test_workflow_config_checks_the_observation_neighbours_for_every_n():
    validate_workflow_config({**WORKFLOW, "env": {"observation": {"kind": "local", "neighbours": 1}}})
    message = r"^env\.observation\.neighbours must be in 0\.\.1 for n_sections=2, got 2 \(n = 2 is in grid\.n\)$"
    with pytest.raises(ValueError, match=message):
        validate_workflow_config({**WORKFLOW, "env": {"observation": {"kind": "local", "neighbours": 2}}})


def test_the_schema_describes_the_observation_and_fills_in_none():
    """A config without env.observation stays without it, so the trainings' params (and a workflow
    directory from before the option) are unchanged; a misspelt key stops at the schema."""
    from snakemake.exceptions import WorkflowError
    from snakemake.utils import validate

    schema = str(ROOT / "workflow/schemas/config.schema.yaml")
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    validate(config, schema=schema)
    assert "observation" not in config["env"]
    config["env"]["observation"] = {"kind": "local", "neighbours": 1}
    validate(config, schema=schema)
    config["env"]["observation"] = {"kind": "local", "neighbors": 1}
    with pytest.raises(WorkflowError, match="'neighbors' was unexpected"):
        validate(config, schema=schema)


def test_workflow_config_checks_the_message_options():
    validate_workflow_config({**WORKFLOW, "train": {"messages": "neighbours", "message_rounds": 3}})
    with pytest.raises(ValueError, match=r"^train\.messages must be one of mean_field, neighbours, got 'ring'$"):
        validate_workflow_config({**WORKFLOW, "train": {"messages": "ring"}})
    with pytest.raises(ValueError, match=r"^train\.message_rounds applies to train\.messages: neighbours"):
        validate_workflow_config({**WORKFLOW, "train": {"message_rounds": 3}})


LOCAL_SETTINGS = {
    "k0": (0, "mean_field", ["mappo", "mappo_nomsg", "ippo"]),
    "k1": (1, "mean_field", ["mappo", "mappo_nomsg", "ippo"]),
    "k0_neighbours": (0, "neighbours", ["mappo"]),
    "k1_neighbours": (1, "neighbours", ["mappo"]),
}


@pytest.mark.parametrize("setting", LOCAL_SETTINGS)
def test_a_local_observability_override_is_one_setting_on_the_ablation_grid(setting):
    """Same budget, precision, seeds and scenarios as the published ablation (whose full-observation
    runs and baselines it reuses), n in {4, 8, 12}; only the observation, messages and archs differ."""
    k, messages, archs = LOCAL_SETTINGS[setting]
    ablation = load_config(ROOT / "workflow/overrides/ablation.yaml")
    override = load_config(ROOT / f"workflow/overrides/local_observability_{setting}.yaml")
    assert override["env"] == {"observation": {"kind": "local", "neighbours": k}}
    assert override["train"] == {**ablation["train"], "messages": messages, "message_rounds": 1}
    assert override.get("budgets") == ablation.get("budgets") and "budget" not in override
    grid, base = override["grid"], ablation["grid"]
    assert grid["archs"] == archs and set(archs) <= set(base["archs"])
    assert grid["n"] == [4, 8, 12] and set(grid["n"]) <= set(base["n"])
    assert grid["seeds"] == base["seeds"] == [0, 1, 2, 3, 4] and grid["scenarios"] == base["scenarios"]
    assert grid["baselines"] == []


def test_the_local_observability_overrides_are_all_of_its_grid():
    found = sorted(p.stem for p in (ROOT / "workflow/overrides").glob("local_observability*.yaml"))
    assert found == sorted(f"local_observability_{s}" for s in LOCAL_SETTINGS)


def test_the_longer_workspace_override_is_the_workspace_task_at_three_times_the_budget():
    """Stacked on workspace.yaml it changes only the budget and narrows the grid; the task,
    scenarios, baselines and precision stay the workspace run's."""
    from snakemake.utils import update_config

    from softarm.budgets import resolve_preset

    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    update_config(config, load_config(ROOT / "workflow/overrides/workspace.yaml"))
    workspace = copy.deepcopy(config)
    longer = load_config(ROOT / "workflow/overrides/workspace_longer.yaml")
    assert set(longer) == {"grid", "budgets"}
    update_config(config, longer)
    validate_workflow_config(config)
    assert config["env"] == workspace["env"] and config["train"] == workspace["train"]
    assert {k: v for k, v in config["grid"].items() if k not in ("archs", "n")} == {
        k: v for k, v in workspace["grid"].items() if k not in ("archs", "n")
    }
    budget, default = resolve_preset(config, "default"), resolve_preset(workspace, "default")
    assert budget.train.updates == 3 * default.train.updates
    assert budget.train.checkpoint_every % budget.evaluate.curve_every == 0
    assert budget.evaluate.episodes == default.evaluate.episodes
