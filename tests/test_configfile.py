"""Reading a config file strictly: hostile files and values are refused in one line, fast.

Every entry of HOSTILE goes through the two readers of a config: the workflow's (load the file,
merge it over config.yaml, the schema, then softarm's checks: what the Snakefile and its rules do
before any job) and ``softarm train --config``.
"""

import time
from pathlib import Path
from typing import NamedTuple

import pytest
import yaml

from softarm import cli
from softarm.configcheck import validate_workflow_config
from softarm.configfile import MAX_CONFIG_BYTES, MAX_CONFIG_VALUES, load_config, resolve_scalars

ROOT = Path(__file__).resolve().parents[1]
BOMB = "".join(
    ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n"]
    + [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]\n" for i in range(1, 10)]
)
"""Nine levels of ten aliases: 10^10 values expanded (its keys are not config sections, the
values count first)."""


class Hostile(NamedTuple):
    text: str
    """The config file."""
    error: str
    """The one-line error of the workflow's checks (a fragment for the schema's)."""
    train: str | None = None
    """The one-line error of ``softarm train --config`` (None: the error above; "" where train does
    not read the key)."""


HOSTILE = {
    "alias bomb": Hostile(
        "train:\n" + "".join(f"  {line}" for line in BOMB.splitlines(keepends=True)),
        f"over {MAX_CONFIG_VALUES} values once its YAML aliases are expanded (an alias bomb?)",
    ),
    "recursive alias": Hostile("train: &a {x: [*a]}\n", "a YAML alias refers to a node that contains it (line 1)"),
    "duplicate key": Hostile("budget: smoke\ntrain: {}\nbudget: paper\n", "duplicate key 'budget' (line 3)"),
    "duplicate nested key": Hostile("train:\n  epochs: 5\n  epochs: 6\n", "duplicate key 'epochs' (line 3)"),
    "file of 50 MB": Hostile("# " + "x" * MAX_CONFIG_BYTES + "\n", "is over 1 MiB (a config is a few KB)"),
    "nested too deeply": Hostile("train: " + "[" * 5000 + "]" * 5000 + "\n", "is nested too deeply"),
    "YTE template": Hostile(
        '__use_yte__: true\nreport:\n  n_boot: ?__import__("os").getpid()\n',
        "__use_yte__ is refused: Snakemake evaluates a YTE template's expressions, which runs code",
    ),
    "actor_hidden 1e9": Hostile(
        "train: {actor_hidden: 1e9}\n", "train.actor_hidden must be an integer in 1..4096, got 1000000000"
    ),
    "init_log_std 1e308": Hostile(
        "train: {init_log_std: 1e308}\n", "train.init_log_std must be in [-20, 20], got 1e+308"
    ),
    "epochs 1e12": Hostile("train: {epochs: 1e12}\n", "train.epochs must be an integer in 1..1000, got 1000000000000"),
    "f_max 1e308": Hostile("env: {task: {f_max: 1e308}}\n", "task.f_max must be in (0, 1e6], got 1e+308"),
    "f_max of 400 digits": Hostile(
        "env: {task: {f_max: 1" + "0" * 400 + "}}\n", "env.task.f_max must be a number, got an integer of 401 digits"
    ),
    "integer of 5000 digits": Hostile(
        "env: {task: {horizon: 1" + "0" * 4999 + "}}\n",
        "env.task.horizon is an integer of 5000 digits, over the 4300 Python reads (line 1)",
    ),
    "disturbance past the horizon": Hostile(
        "env: {disturbance: {step: 5000}}\n",
        "env.disturbance.step=5000 is beyond the episode: task.horizon=1000 control steps (steps 0..999)",
        "",  # a training runs the nominal scenario only
    ),
    "failure past the horizon": Hostile(
        "env: {task: {horizon: 200}, failure: {step_range: [0, 200]}}\n",
        "env.failure.step_range[1]=200 is beyond the episode: task.horizon=200 control steps (steps 0..199)",
        "",
    ),
    "mixed-type keys": Hostile("env: {task: {1: 2, foo: 3}}\n", "unknown key env.task.1 (allowed: blowup_distance, "),
    "gravity inf": Hostile("env: {physics: {gravity: .inf}}\n", "physics.gravity must be in [-1000, 1000], got inf"),
    "target far away": Hostile(
        "env: {task: {target: [1e9, 0, 0]}}\n", "task.target[0] must be in [-100, 100], got 1000000000.0"
    ),
    "a billion substeps": Hostile(
        "env: {physics: {dt: 2e-12}}\n", "makes 1000000000 substeps per task.control_dt=0.002; at most 100000"
    ),
    "horizon 1e9": Hostile("env: {task: {horizon: 1e9}}\n", "task.horizon must be an integer in 1..1000000"),
    "updates 1e12": Hostile(
        "budgets: {default: {train: {updates: 1e12}}}\n",
        "1000000000000 is greater than the maximum of 10000000",
        "budget.updates must be an integer in 1..10000000, got 1000000000000",
    ),
    "num_arms 1e6": Hostile(
        "budgets: {default: {train: {num_arms: 1e6}}}\n",
        "1000000 is greater than the maximum of 4096",
        "budget.num_arms must be an integer in 1..4096, got 1000000",
    ),
    "seed 2**32": Hostile(
        "grid: {seeds: [0, 4294967296]}\n", "4294967296 is greater than the maximum of 4294967295", ""
    ),
    "evaluation seed 2**64": Hostile(
        "evaluation: {seed: 18446744073709551616}\n", "is greater than the maximum of 4294967295", ""
    ),
    "n_boot 1e9": Hostile("report: {n_boot: 1e9}\n", "1000000000 is greater than the maximum of 1000000", ""),
    "checkpoint_minutes 1e12": Hostile(
        "checkpoint_minutes: 1e12\n", "1000000000000 is greater than the maximum of 100000", ""
    ),
}


def workflow_checks(path: Path) -> None:
    """What happens to a config file before any job of the workflow: read, merged over config.yaml,
    numbers resolved, the schema's check, softarm's checks."""
    from snakemake.utils import update_config, validate

    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    update_config(config, load_config(path))
    config = resolve_scalars(config)
    validate(config, schema=str(ROOT / "workflow/schemas/config.schema.yaml"))
    validate_workflow_config(config)


@pytest.mark.parametrize("name", HOSTILE)
def test_a_hostile_config_stops_the_workflow_in_one_line_before_any_job(tmp_path, name):
    path = tmp_path / "override.yaml"
    path.write_text(HOSTILE[name].text)
    start = time.monotonic()
    with pytest.raises(Exception) as err:  # ValueError from softarm, WorkflowError from the schema
        workflow_checks(path)
    assert time.monotonic() - start < 10
    message = str(err.value)
    assert HOSTILE[name].error in message
    if isinstance(err.value, ValueError):
        assert "\n" not in message
        assert message.startswith(f"config file {path}") or not HOSTILE[name].error.startswith(("over", "dupl"))


@pytest.mark.parametrize("name", [name for name, hostile in HOSTILE.items() if hostile.train != ""])
def test_softarm_train_refuses_a_hostile_config_in_one_line(tmp_path, capsys, name):
    path = tmp_path / "c.yaml"
    path.write_text(HOSTILE[name].text)
    out = tmp_path / "run"
    start = time.monotonic()
    code = cli.main(["train", "--arch", "ppo", "--n", "2", "--out", str(out), "--config", str(path), "--no-progress"])
    assert time.monotonic() - start < 10
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and err.startswith("softarm train: error:")
    assert (HOSTILE[name].train or HOSTILE[name].error) in err
    assert not out.exists()


def test_softarm_train_refuses_a_seed_numpy_cannot_take(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["train", "--arch", "ppo", "--n", "2", "--seed", str(2**32), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "softarm train: error: seed must be an integer in 0..4294967295, got 4294967296"
    assert not out.exists()


def test_an_alias_bomb_snakemake_loaded_is_refused_fast():
    """Snakemake's own reader keeps the aliases as shared objects; the first traversal would expand them."""
    data = yaml.safe_load(BOMB)
    start = time.monotonic()
    with pytest.raises(ValueError, match=f"^config holds over {MAX_CONFIG_VALUES} values once its YAML aliases"):
        resolve_scalars(data)
    assert time.monotonic() - start < 1
    looped: list = []
    looped.append(looped)
    with pytest.raises(ValueError, match=r"^config contains itself \(a recursive YAML alias\)$"):
        resolve_scalars({"train": looped})


def test_merge_keys_and_plain_aliases_still_read(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(
        "train: &t {epochs: 3, clip: 0.1}\n"
        "budgets:\n"
        "  smoke: {train: *t}\n"
        "  default:\n"
        "    train: {<<: {updates: 4, num_arms: 8}, updates: 5}\n"
    )
    config = load_config(path)
    assert config["train"] == config["budgets"]["smoke"]["train"] == {"epochs": 3, "clip": 0.1}
    assert config["budgets"]["default"]["train"] == {"updates": 5, "num_arms": 8}


@pytest.mark.parametrize(
    "path",
    [ROOT / "config.yaml", *sorted((ROOT / "workflow/overrides").glob("*.yaml"))],
    ids=lambda p: p.stem,
)
def test_every_shipped_config_reads_strictly(path):
    workflow_checks(path)
