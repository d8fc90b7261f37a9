import pytest

from softarm import cli
from tests.rl.rl_helpers import ROOT, write_config


def main(argv):
    return cli.main(["train", *argv])


def test_train_is_a_softarm_command(capsys):
    assert cli.COMMANDS["train"] == "softarm.commands.train"
    with pytest.raises(SystemExit):
        cli.main(["train", "--help"])
    assert "--arch" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--arch", "sac", "--n", "2"], "arch must be one of"),
        (["--arch", "ppo", "--n", "0"], "n_sections"),
        (["--arch", "mappo", "--n", "13"], "n_sections"),
        (["--arch", "ppo", "--n", "2", "--budget", "huge"], "budget must be one of"),
        (["--arch", "ppo", "--n", "2", "--config", "missing.yaml"], "does not exist"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, args, fragment):
    out = tmp_path / "run"
    assert main([*args, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err and err.startswith("softarm train: error:")
    assert not out.exists()


@pytest.mark.parametrize(
    "section, values, fragment",
    [
        ("train", {"clip_range": 0.1}, "unknown key train.clip_range"),
        ("budget", {"updates": 0}, "budget.updates must be an integer in 1..10000000"),
    ],
)
def test_bad_config_key_exits_2(tmp_path, capsys, section, values, fragment):
    config = write_config(tmp_path / "c.yaml", **{section: values})
    out = tmp_path / "run"
    assert main(["--arch", "ppo", "--n", "2", "--budget", "smoke", "--out", str(out), "--config", str(config)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err
    assert not out.exists()


def test_project_config_overrides_no_preset():
    from softarm.budgets import PRESETS, resolve_preset
    from softarm.configfile import load_config
    from softarm.rl.hparams import resolve_hparams

    config = load_config(ROOT / "config.yaml")
    assert resolve_hparams(config).clip == 0.2
    for name, preset in PRESETS.items():  # the README's numbers are the presets'
        assert resolve_preset(config, name) == preset
    assert PRESETS["paper"].train.updates == 10_000 and PRESETS["paper"].evaluate.episodes == 10_000
