"""The CLI's promise: an input it cannot use, or a file system that fails it, is one line on stderr
(exit status 2 for the input, 1 for the file system), never a traceback.

HOSTILE holds the inputs that once gave a traceback; a new path to one of them fails here.
"""

import errno
import io
import os
from pathlib import Path
from typing import NamedTuple

import pytest
import torch

from softarm import cli
from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES, STEPS
from softarm.rl.checkpoint import save_checkpoint
from tests.lake.test_query import CELL, table_of


@pytest.fixture(autouse=True)
def _no_mlflow(monkeypatch):
    monkeypatch.setenv("SOFTARM_NO_MLFLOW", "1")


@pytest.fixture(scope="module")
def payload():
    """A real checkpoint payload of an untrained PPO n = 2, to craft fields into."""
    from softarm.rl.train import Learner, resolve_spec

    return Learner(resolve_spec("ppo", 2, 0, "smoke")).payload()


def crafted(payload: dict, name: str) -> dict:
    """``payload`` with one field crafted as ``name`` says."""
    config = payload["config"]
    changes = {
        "no model": {"model": None},
        "no config.train": {"config": {k: v for k, v in config.items() if k != "train"}},
        "arch sac": {"arch": "sac"},
        "n 50": {"n_sections": 50},
        "n 3 (size mismatch)": {"n_sections": 3},
        "actor_hidden 64 (size mismatch)": {"config": {**config, "train": {**config["train"], "actor_hidden": 64}}},
        "seed -5": {"seed": -5},
        "update -1": {"update": -1},
        "seed 'zero'": {"seed": "zero"},
        "empty normalizer": {"normalizer": {}},
    }[name]
    out = {k: v for k, v in payload.items() if k != "format"} | changes
    return {k: v for k, v in out.items() if v is not None}


class FullDisk(io.FileIO):
    """A file whose writes fail past 4 KB as on a full file system: ENOSPC, no file named."""

    def write(self, data) -> int:
        if self.tell() + len(data) > 4096:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return super().write(data)


def full_disk(monkeypatch) -> None:
    monkeypatch.setattr("softarm.atomic.os.fdopen", lambda fd, *args, **kwargs: io.BufferedWriter(FullDisk(fd, "wb")))


def read_only(monkeypatch) -> None:
    def refuse(path, *args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), os.fspath(path))

    monkeypatch.setattr("softarm.atomic.tempfile.mkstemp", lambda *a, dir=None, **k: refuse(dir))


class Hostile(NamedTuple):
    argv: tuple[str, ...]
    """The command line; LAKE, CKPT (the crafted checkpoint), OUT and CONFIG are filled in."""
    error: str
    """What the one line says after ``softarm COMMAND: error:`` (LAKE, CKPT, OUT filled in)."""
    status: int = 2
    fault: str | None = None
    """``crafted field`` (CKPT holds it), or the file system's failure: full_disk, read_only."""


EVALUATE = (
    "evaluate",
    "--scenario",
    "nominal",
    "--eval-seed",
    "0",
    "--episodes",
    "2",
    "--step-episodes",
    "0",
    "--quiet",
)
CRAFTED = "does not hold a softarm policy: "
HOSTILE = {
    "--where cast that fails on the rows": Hostile(
        ("lake", "summary", "--lake", "LAKE", "--where", "CAST(scenario AS INT) = 1"),
        "--where 'CAST(scenario AS INT) = 1' fails on the lake's rows: conversion from `str` to `i32` failed",
    ),
    "csv of a list column": Hostile(
        ("lake", "sql", "--lake", "LAKE", "--format", "csv", "SELECT nodes FROM steps"),
        "--format csv cannot hold column 'nodes' of type List(Float64): use --format json or table",
    ),
    "csv of a struct column": Hostile(
        ("lake", "sql", "--lake", "LAKE", "--format", "csv", "SELECT {'a': n} AS s FROM episodes"),
        "--format csv cannot hold column 's' of type Struct({'a': Int64})",
    ),
    "json of a BLOB": Hostile(
        ("lake", "sql", "--lake", "LAKE", "--format", "json", "SELECT 'abc'::BLOB AS b"),
        "--format json cannot hold column 'b' of type Binary (a BLOB): use --format table, or hex() or base64()",
    ),
    "json of a BLOB in a list of structs": Hostile(
        ("lake", "sql", "--lake", "LAKE", "--format", "json", "SELECT [{'x': 'a'::BLOB}] AS v"),
        "--format json cannot hold column 'v'",
    ),
    "a type polars cannot read": Hostile(
        ("lake", "sql", "--lake", "LAKE", "SELECT INTERVAL 3 DAY AS v"),
        "the query's result cannot be read: could not import from `month_day_nano_interval` type",
    ),
    "a directory as --checkpoint": Hostile(
        (*EVALUATE, "--checkpoint", "LAKE", "--out", "OUT"), "checkpoint LAKE is a directory, not a checkpoint file"
    ),
    "no model": Hostile(
        (*EVALUATE, "--checkpoint", "CKPT"), f"checkpoint CKPT {CRAFTED}no model mapping", 2, "crafted"
    ),
    "no config.train": Hostile(
        (*EVALUATE, "--checkpoint", "CKPT"), f"checkpoint CKPT {CRAFTED}config.train is not a mapping", 2, "crafted"
    ),
    "arch sac": Hostile(
        (*EVALUATE, "--checkpoint", "CKPT"),
        f"checkpoint CKPT {CRAFTED}arch must be one of ppo, mappo, ippo, mappo_nomsg, ppo_shaped, mappo_team, "
        "got 'sac'",
        2,
        "crafted",
    ),
    "n 50": Hostile(
        (*EVALUATE, "--checkpoint", "CKPT"), f"{CRAFTED}n_sections must be an integer in 1..12, got 50", 2, "crafted"
    ),
    "n 3 (size mismatch)": Hostile((*EVALUATE, "--checkpoint", "CKPT"), f"{CRAFTED}size mismatch for ", 2, "crafted"),
    "actor_hidden 64 (size mismatch)": Hostile(
        (*EVALUATE, "--checkpoint", "CKPT"), f"{CRAFTED}size mismatch for actor.0.weight", 2, "crafted"
    ),
    "seed -5": Hostile(
        (*EVALUATE, "--checkpoint", "CKPT"), f"{CRAFTED}seed must be an integer in 0..4294967295, got -5", 2, "crafted"
    ),
    "update -1": Hostile(
        (*EVALUATE, "--checkpoint", "CKPT"), f"{CRAFTED}update must be an integer in 0..", 2, "crafted"
    ),
    "seed 'zero'": Hostile(
        (*EVALUATE, "--checkpoint", "CKPT"),
        f"{CRAFTED}seed must be an integer in 0..4294967295, got 'zero'",
        2,
        "crafted",
    ),
    "empty normalizer": Hostile((*EVALUATE, "--checkpoint", "CKPT"), f"{CRAFTED}no 'mean'", 2, "crafted"),
    "evaluate on a full disk": Hostile(
        (*EVALUATE, "--policy", "random", "--n", "2", "--out", "OUT"), "No space left on device: OUT", 1, "full_disk"
    ),
    "evaluate on a read-only file system": Hostile(
        (*EVALUATE, "--policy", "random", "--n", "2", "--out", "OUT"), "Read-only file system: OUT/", 1, "read_only"
    ),
    "train on a full disk": Hostile(
        (
            "train",
            "--arch",
            "ppo",
            "--n",
            "2",
            "--budget",
            "smoke",
            "--config",
            "CONFIG",
            "--out",
            "OUT",
            "--no-progress",
        ),
        "No space left on device: OUT",
        1,
        "full_disk",
    ),
}


@pytest.mark.parametrize("name", HOSTILE)
def test_a_hostile_input_is_one_line(tmp_path, capsys, monkeypatch, payload, name):
    hostile = HOSTILE[name]
    lake, out, ckpt, config = tmp_path / "lake", tmp_path / "out", tmp_path / "crafted.pt", tmp_path / "c.yaml"
    write_table(lake, EPISODES, CELL, "part-0.parquet", table_of(EPISODES, 3))
    write_table(lake, STEPS, CELL, "part-0.parquet", table_of(STEPS, 2))
    config.write_text(
        "env: {task: {horizon: 20}}\n"
        "budgets: {smoke: {train: {updates: 1, rollout_steps: 64, num_arms: 4, checkpoint_every: 1}}}\n"
    )
    if hostile.fault == "crafted":
        save_checkpoint(ckpt, crafted(payload, name))
    elif hostile.fault is not None:
        {"full_disk": full_disk, "read_only": read_only}[hostile.fault](monkeypatch)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "garbage://nowhere")  # a training's store: one warning at most
    places = {"LAKE": str(lake), "OUT": str(out), "CKPT": str(ckpt), "CONFIG": str(config)}

    def fill(text: str) -> str:
        for key, value in places.items():
            text = text.replace(key, value)
        return text

    status = cli.main([fill(arg) for arg in hostile.argv])
    err = capsys.readouterr().err
    lines = err.splitlines()  # a training says its precision first
    assert status == hostile.status and "Traceback" not in err, err
    assert lines[-1].startswith(f"softarm {hostile.argv[0]}: error: ") and err.count(": error: ") == 1, err
    assert fill(hostile.error) in lines[-1]
    assert not list(Path(out).rglob("part-*.parquet")) and not list(Path(out).rglob("*.pt"))  # nothing half-written


def test_the_checkpoints_the_crafted_ones_come_from_evaluate(tmp_path, capsys, payload):
    ckpt = tmp_path / "update_00000.pt"
    save_checkpoint(ckpt, {k: v for k, v in payload.items() if k != "format"})
    assert cli.main([*EVALUATE, "--checkpoint", str(ckpt), "--out", str(tmp_path / "lake")]) == 0
    assert "episodes: " in capsys.readouterr().out
    assert isinstance(payload["model"]["log_std"], torch.Tensor)


RANDOM_EVALUATION = ("evaluate", "--policy", "random", "--n", "2", "--scenario", "nominal", "--eval-seed", "0")


@pytest.mark.parametrize(
    "argv, flag",
    [
        # --seed names training seeds only: evaluate's action-noise seed is --eval-seed, and an
        # abbreviation may not pass for --seed-label.
        ((*RANDOM_EVALUATION, "--seed", "1"), "--seed"),
        ((*RANDOM_EVALUATION, "--expect-n", "2"), "--expect-n"),
        ((*RANDOM_EVALUATION, "--arch-label", "random"), "--arch-label"),
        ((*RANDOM_EVALUATION, "--episo", "1"), "--episo"),
        (("render", "--policy", "random", "--n", "2", "--seed", "0", "--out", "x.gif"), "--seed"),
        (("physics", "--seed", "0"), "--seed"),
        (("workflow", "write-config", "--mapping", "{}", "--out", "x.yaml", "--json", "{}"), "--json"),
    ],
)
def test_a_flag_has_one_name_only(argv, flag, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(list(argv))
    assert exit_.value.code == 2
    assert f"unrecognized arguments: {flag}" in capsys.readouterr().err


BOUNDED_FLAGS = [
    (("report", "aggregate", "--n-boot", "0"), "--n-boot", "1..1000000, got 0"),  # was an IndexError
    (("report", "aggregate", "--n-boot", "-5"), "--n-boot", "1..1000000, got -5"),  # numpy's negative dimensions
    (("report", "improvement", "--n-boot", "0"), "--n-boot", "1..1000000, got 0"),
    (("report", "compare", "--n-boot", "0"), "--n-boot", "1..1000000, got 0"),
    (("report", "workspace", "--n-boot", "0"), "--n-boot", "1..1000000, got 0"),
    (("report", "observability", "--n-boot", "0"), "--n-boot", "1..1000000, got 0"),
    (("report", "aggregate", "--n-boot", "ten"), "--n-boot", "1..1000000, got ten"),
    (("report", "workspace", "--bins", "100000000", "100000000", "6"), "--bins", "1..1000, got 100000000"),  # memory
    (("report", "workspace", "--bins", "6", "0", "6"), "--bins", "1..1000, got 0"),
]


@pytest.mark.parametrize(
    ("argv", "flag", "expected"), BOUNDED_FLAGS, ids=[" ".join(a[1:]) for a, _, _ in BOUNDED_FLAGS]
)
def test_a_count_out_of_its_bounds_is_refused_where_it_is_parsed(argv, flag, expected, capsys):
    """Checked by the flag's type (softarm.commands.bounded_int), before any lake is read."""
    with pytest.raises(SystemExit) as exit_:
        cli.main(list(argv))
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "Traceback" not in err
    assert (
        err.splitlines()[-1] == f"softarm {argv[0]} {argv[1]}: error: argument {flag}: must be an integer in {expected}"
    )
