"""Hostile inputs, one row each: what is planted in the working directory or passed on the command
line, the commands it is given to, and the one-line error each gets. Every row also checks that
the command wrote nothing (in the working directory or in the folder beside it) and returned (a
FIFO is never opened, a link never followed), so that a new reader or writer cannot let one of
them through again.
"""

import fcntl
import hashlib
import os
import shutil
import stat
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from softarm import cli
from softarm.lake.schema import EPISODES, TRAINING

CELL = {"arch": "ppo", "n": 4, "seed": 0, "scenario": "nominal", "update": 200}
PART = Path("lake") / EPISODES.partition_dir(**CELL)
"""The lake's one episodes partition, relative to the working directory (as a user names it)."""
OUTSIDE = Path("../outside")
"""A folder beside the working directory, holding a part file and a table of its own."""

READERS = [["lake", "summary", "--lake", "lake"], ["lake", "sql", "SELECT count(*) FROM episodes", "--lake", "lake"]]
EVALUATE = ["evaluate", "--policy", "random", "--n", "2", "--scenario", "nominal", "--episodes", "1"]
EVALUATE += ["--out", "lake", "--no-mlflow", "--quiet"]
INGEST = ["lake", "ingest-training", "--run", "run", "--n", "4", "--out", "lake"]
TRAIN = ["train", "--arch", "ppo", "--n", "2", "--budget", "smoke", "--no-progress", "--out"]


def rows(spec, count: int) -> pa.Table:
    columns = {}
    for field in spec.schema:
        if pa.types.is_boolean(field.type):
            columns[field.name] = pa.array([False] * count)
        elif pa.types.is_integer(field.type):
            columns[field.name] = pa.array(range(count), field.type)
        else:
            columns[field.name] = pa.array([0.5] * count, field.type)
    return pa.table(columns)


def copy_of_part(path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(PART / "part-0.parquet", path)
    return path


def link(path, target, folder: bool = False) -> Path:
    Path(path).symlink_to(target, target_is_directory=folder)
    return Path(path)


def linked_table() -> Path:
    shutil.rmtree("lake/episodes")
    return link("lake/episodes", (OUTSIDE / "episodes").resolve(), folder=True)


def lake_linked_out() -> Path:
    """``lake`` a link to a lake elsewhere holding a writer's temporary a day old (stale)."""
    shutil.rmtree("lake")
    stale = OUTSIDE / ".tmp" / ".part-0.parquet.otherhost-1.abc.tmp"
    stale.parent.mkdir(exist_ok=True)
    stale.write_bytes(b"a writer's")
    os.utime(stale, (0, 0))
    return link("lake", OUTSIDE.resolve(), folder=True)


def fifo(path) -> Path:
    os.mkfifo(path)
    return Path(path)


HELD: list[int] = []
"""Descriptors of the locks a row holds while its commands run (released with the test process)."""


def run_in_use() -> str:
    """``run`` held by a training (this process, for the test): its lock taken, as a writer holds it."""
    fd = os.open("run/train.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    os.write(fd, f"{os.getpid()}\n".encode())
    HELD.append(fd)
    return str(os.getpid())


CELLS = "lake/episodes/arch=ppo/n=4"
HIDDEN = "a hidden part file (a part file's name starts with neither . nor _)"
# (id, plant (returns the culprit, or None), commands, the start of the error after "softarm X: error: ")
HOSTILE = [
    # The lake: what is not a part file is named, by every reader.
    ("hidden-dot", lambda: copy_of_part(PART / ".x.parquet"), READERS, f"lake file {{culprit}}: {HIDDEN}"),
    ("hidden-underscore", lambda: copy_of_part(PART / "_x.parquet"), READERS, f"lake file {{culprit}}: {HIDDEN}"),
    (
        "link-to-a-part-inside",
        lambda: link(PART / "part-1.parquet", "part-0.parquet"),
        READERS,
        "lake file {culprit}: a symbolic link (the lake holds its own files, not links)",
    ),
    (
        "link-to-a-part-outside",
        lambda: link(PART / "part-1.parquet", (OUTSIDE / "x.parquet").resolve()),
        READERS,
        "lake file {culprit}: a symbolic link (the lake holds its own files, not links)",
    ),
    (
        "link-to-a-folder-inside",
        lambda: link(PART.parent / "update=300", PART.resolve(), folder=True),
        READERS,
        "lake file {culprit}: a symbolic link",
    ),
    (
        "link-to-a-folder-outside",
        lambda: link("lake/episodes/arch=mappo", (OUTSIDE / "episodes/arch=ppo").resolve(), folder=True),
        READERS,
        "lake file {culprit}: a symbolic link",
    ),
    ("linked-table", linked_table, READERS, "lake table {culprit}: a symbolic link, not a folder"),
    ("link-loop", lambda: link(PART / "loop.parquet", "loop.parquet"), READERS, "lake file {culprit}: a symbolic link"),
    (
        "folder-loop",
        lambda: link(PART / "again", "again", folder=True),
        READERS,
        "lake file {culprit}: a symbolic link",
    ),
    ("fifo", lambda: fifo(PART / "part-9.parquet"), READERS, "lake file {culprit}: a FIFO, not a regular file"),
    (
        "partition-beyond-int64",
        lambda: copy_of_part(f"{CELLS}/seed=99999999999999999999/scenario=nominal/update=200/part-0.parquet"),
        READERS,
        "lake file {culprit}: partition seed=99999999999999999999 is beyond int64 (at most 9223372036854775807)",
    ),
    (
        "partition-not-a-plain-name",
        lambda: copy_of_part("lake/episodes/arch=a%2Fb/n=4/seed=0/scenario=nominal/update=200/part-0.parquet"),
        READERS,
        "lake file {culprit}: partition arch=a%2Fb is not a plain name (letters, digits, _ and -)",
    ),
    # A partition value not written as its type writes it is a second name for a cell (an alias).
    *(
        (
            f"partition-alias-{name}",
            lambda alias=alias: copy_of_part(
                f"lake/episodes/arch=ppo/{alias}/scenario=nominal/update=200/part-0.parquet"
            ),
            READERS,
            f"lake file {{culprit}}: partition {alias.split('/')[which]} {problem}",
        )
        for name, alias, which, problem in (
            ("leading-zero", "n=04/seed=0", 0, "is not the canonical text of its value (n=4)"),
            ("plus-sign", "n=+4/seed=0", 0, "is not an integer"),
            ("float", "n=4/seed=1.0", 1, "is not an integer"),
            ("hex", "n=4/seed=0x1", 1, "is not an integer"),
        )
    ),
    # Values that would become a partition or a column the lake cannot hold: refused by flag.
    (
        "seed-label-beyond-int64",
        None,
        [[*EVALUATE, "--eval-seed", "1", "--seed-label", "99999999999999999999"]],
        "--seed-label must be <= 4294967295, got 99999999999999999999",
    ),
    (
        "eval-seed-beyond-numpy",
        None,
        [[*EVALUATE, "--eval-seed", str(2**32)]],
        "--eval-seed must be <= 4294967295, got 4294967296",
    ),
    (
        "training-seed-beyond-numpy",
        None,
        [[*INGEST, "--arch", "ppo", "--seed", str(2**32)]],
        "--seed must be in 0..4294967295, got 4294967296",
    ),
    (
        "training-arch-unknown",
        None,
        [[*INGEST, "--arch", "sac", "--seed", "0"]],
        "--arch must be one of ppo, mappo, ippo, mappo_nomsg, ppo_shaped, mappo_team; got 'sac'",
    ),
    # Labels a run's own summary contradicts would file it under another cell.
    (
        "training-under-other-labels",
        None,
        [[*INGEST, "--arch", "mappo", "--seed", "0"], [*INGEST, "--arch", "ppo", "--seed", "7"]],
        "training summary run/train_summary.json is of arch=ppo n=4 seed=0, not --",
    ),
    # A scenario whose event falls past the horizon would run as nominal, recorded as disturbed.
    *(
        (
            f"{scenario}-past-the-horizon",
            lambda: Path("late.yaml").write_text("env: {disturbance: {step: 5000}, failure: {step: 5000}}\n") and None,
            [[*EVALUATE[:5], "--scenario", scenario, *EVALUATE[7:], "--eval-seed", "0", "--config", "late.yaml"]],
            f"{section}.step=5000 is beyond the episode: task.horizon=1000 control steps (steps 0..999), "
            f"so the {scenario} scenario would run as nominal",
        )
        for scenario, section in (("disturbance", "disturbance"), ("actuator_failure", "failure"))
    ),
    # Writes that a link would take out of the working directory.
    (
        "lake-linked-out",
        lake_linked_out,
        [[*INGEST, "--arch", "ppo", "--seed", "0"]],
        "refusing to write lake/training/arch=ppo/n=4/seed=0/part-0.parquet: {culprit} is a symbolic link out of "
        "the working directory {work}",
    ),
    (
        "run-folder-linked-out",
        lambda: link("runs", OUTSIDE.resolve(), folder=True),
        [[*TRAIN, "runs/ppo"]],
        "refusing to write runs/ppo: runs is a symbolic link out of the working directory {work}",
    ),
    (
        "run-checkpoints-linked-out",
        lambda: link("run/checkpoints", OUTSIDE.resolve(), folder=True),
        [[*TRAIN, "run"]],
        "refusing to write run/checkpoints: run/checkpoints is a symbolic link out of the working directory {work}",
    ),
    # A run folder has one writer: a second training into it would interleave their checkpoints.
    ("run-folder-in-use", run_in_use, [[*TRAIN, "run"]], "run folder run in use by pid {culprit}"),
    (
        "config-folder-linked-out",
        lambda: link("results", OUTSIDE.resolve(), folder=True),
        [["workflow", "write-config", "--mapping", "{}", "--out", "results/config/env.yaml"]],
        "refusing to write results/config/env.yaml: {culprit} is a symbolic link out of the working directory {work}",
    ),
]


def snapshot(root: Path) -> dict[str, str]:
    """Every entry under ``root``: a regular file's bytes' hash, a link's target, else its type."""
    found = {}
    for folder, dirs, files in os.walk(root):
        for name in dirs + files:
            path = Path(folder) / name
            mode = path.lstat().st_mode
            if stat.S_ISLNK(mode):
                found[str(path)] = f"-> {os.readlink(path)}"
            elif stat.S_ISREG(mode):
                found[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
            else:
                found[str(path)] = stat.filemode(mode)
    return found


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """``work`` (the working directory: a lake of one partition, a training run) beside ``outside``."""
    from softarm.lake.io import write_table

    work, outside = tmp_path / "work", tmp_path / "outside"
    write_table(work / "lake", EPISODES, CELL, "part-0.parquet", rows(EPISODES, 3))
    write_table(outside, EPISODES, CELL, "part-0.parquet", rows(EPISODES, 3))
    pq.write_table(rows(EPISODES, 3), outside / "x.parquet")
    (work / "run").mkdir()
    pq.write_table(rows(TRAINING, 2), work / "run" / "metrics.parquet")
    (work / "run" / "train_summary.json").write_text('{"arch": "ppo", "n": 4, "seed": 0}')
    monkeypatch.chdir(work)
    monkeypatch.setenv("SOFTARM_NO_MLFLOW", "1")
    return tmp_path


@pytest.mark.timeout(120)
@pytest.mark.parametrize(
    ("plant", "commands", "message"), [row[1:] for row in HOSTILE], ids=[row[0] for row in HOSTILE]
)
def test_a_hostile_input_gets_one_line_and_changes_nothing(workdir, capsys, plant, commands, message):
    culprit = plant() if plant is not None else None
    before = snapshot(workdir)
    expected = message.format(culprit=culprit, work=Path.cwd())
    for argv in commands:
        code = cli.main(argv)
        out, err = capsys.readouterr()
        assert (code, out) == (2, ""), err
        assert len(err.splitlines()) == 1 and err.startswith(f"softarm {argv[0]}: error: {expected}"), err
    assert snapshot(workdir) == before
