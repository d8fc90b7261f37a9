"""A training inside the workflow survives kills: README "Interrupted runs", command for command.

One training (ppo n=2 seed 0, a small budget) is interrupted four times at moments drawn by the
test: SIGKILL of the training job, SIGKILL of snakemake's whole process group (a power loss),
SIGTERM of the whole group (what Slurm sends at a time limit) and SIGKILL of snakemake alone
(the training finishes as an orphan). After each, the test types what the README says
(`snakemake --unlock`, then the same command); the end result must equal an uninterrupted run.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import time
from pathlib import Path

import polars as pl
import pytest
import yaml

from softarm.rl.train import DETERMINISTIC_COLUMNS
from tests.workflow.workflow_helpers import BIN, copy_workflow, snakemake, workflow_env

RUN = "results/runs/ppo/n2/seed0"
TARGET = f"{RUN}/train_summary.json"
UPDATES = 40
OVERRIDES = {
    "budget": "smoke",
    "budgets": {"smoke": {"train": {"updates": UPDATES, "rollout_steps": 64, "num_arms": 4, "checkpoint_every": 2}}},
}
COMMAND = [TARGET, "--cores", "1", "--configfile", "config.yaml", "override.yaml"]
"""The user's command (after `snakemake`), typed again after every interruption."""


def newest(workdir: Path) -> int:
    """The newest update saved in the run's resume/ folder (0 if none)."""
    return max((int(p.stem[7:]) for p in (workdir / RUN / "resume").glob("update_*.pt")), default=0)


def trainers(session: int) -> list[int]:
    """Pids of the `softarm train` processes of this run in the snakemake session ``session``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
            if os.getsid(int(entry.name)) == session and b"train" in argv and RUN.encode() in argv:
                found.append(int(entry.name))
        except (OSError, ProcessLookupError):
            continue
    return found


def start(workdir: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / "snakemake"), *COMMAND],
        cwd=workdir,
        env=workflow_env(),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def run_until_progress(workdir: Path, rng: random.Random) -> tuple[subprocess.Popen, int]:
    """Start the workflow; return it once its training has saved a new update and then run on
    for a random moment (hidden from the code), with the trainer's pid."""
    before = newest(workdir)
    proc = start(workdir)
    deadline = time.monotonic() + 300
    while newest(workdir) <= before:
        assert proc.poll() is None, f"workflow ended before it could be interrupted:\n{proc.stdout.read()[-3000:]}"
        assert time.monotonic() < deadline, "no training progress within 300 s"
        time.sleep(0.01)
    time.sleep(rng.uniform(0.0, 0.6))
    pids = trainers(proc.pid)
    assert len(pids) == 1, pids
    return proc, pids[0]


def unlock(workdir: Path) -> None:
    result = snakemake(workdir, "--unlock")
    assert result.returncode == 0, result.stderr[-3000:]


def running(pid: int) -> bool:
    """Alive and not a zombie (an orphan's zombie may wait for a reaper that never comes)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_gone(pid: int, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while running(pid):
        assert time.monotonic() < deadline, f"process {pid} still running"
        time.sleep(0.05)


def listing(run: Path) -> dict[str, list[str]]:
    return {folder: sorted(p.name for p in (run / folder).iterdir()) for folder in ("checkpoints", "resume")}


@pytest.mark.slow
def test_training_killed_four_ways_resumes_to_the_uninterrupted_result(tmp_path):
    (tmp_path / "reference").mkdir()
    (tmp_path / "killed").mkdir()
    reference, workdir = copy_workflow(tmp_path / "reference"), copy_workflow(tmp_path / "killed")
    for where in (reference, workdir):
        (where / "override.yaml").write_text(yaml.safe_dump(OVERRIDES))
    done = snakemake(reference, *COMMAND)
    assert done.returncode == 0, done.stderr[-3000:]

    rng = random.Random(9)
    log = workdir / "logs/train/ppo_n2_seed0.log"

    # 1. SIGKILL of the training job: snakemake reports the failure and stops.
    proc, trainer = run_until_progress(workdir, rng)
    os.kill(trainer, signal.SIGKILL)
    assert proc.wait(timeout=120) != 0
    first = newest(workdir)
    unlock(workdir)

    # 2. SIGKILL of snakemake's whole process group (a power loss, an OOM kill of the session).
    proc, trainer = run_until_progress(workdir, rng)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    wait_gone(trainer)
    second = newest(workdir)
    unlock(workdir)

    # 3. SIGTERM to every process of the group, as Slurm sends it at a time limit: the trainer
    # checkpoints the last completed update and exits 143, snakemake waits for it.
    proc, trainer = run_until_progress(workdir, rng)
    os.killpg(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=120) != 0
    stopped = [line for line in log.read_text().splitlines() if "stopped by SIGTERM" in line]
    assert len(stopped) == 1 and f"after update {newest(workdir)} " in stopped[0], log.read_text()[-2000:]
    third = newest(workdir)
    unlock(workdir)

    # 4. SIGKILL of snakemake alone: the training runs on to its end, an orphan; its outputs exist
    # but are marked incomplete, so the rerun (rerun-incomplete, profiles/default) runs it again.
    proc, trainer = run_until_progress(workdir, rng)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    wait_gone(trainer, timeout=300)
    assert newest(workdir) == UPDATES and (workdir / TARGET).is_file()
    assert 0 < first <= second <= third < UPDATES, (first, second, third)
    unlock(workdir)

    finish = snakemake(workdir, *COMMAND)
    assert finish.returncode == 0, finish.stderr[-3000:]
    assert "IncompleteFilesException" not in finish.stderr
    assert f"from update {UPDATES}" in log.read_text()  # the finished training was reloaded, not redone
    nothing = snakemake(workdir, "-n", *COMMAND)
    assert nothing.returncode == 0 and "Nothing to be done" in nothing.stdout + nothing.stderr

    a, b = reference / RUN, workdir / RUN
    final = f"checkpoints/update_{UPDATES:05d}.pt"
    assert (a / final).read_bytes() == (b / final).read_bytes()
    assert listing(a) == listing(b)
    columns = ["update", "env_steps", *DETERMINISTIC_COLUMNS]  # the timing columns are wall-clock
    ma, mb = pl.read_parquet(a / "metrics.parquet"), pl.read_parquet(b / "metrics.parquet")
    assert ma.height == mb.height == UPDATES and ma.select(columns).equals(mb.select(columns))
    sa, sb = json.loads((a / "train_summary.json").read_text()), json.loads((b / "train_summary.json").read_text())
    for key in ("arch", "n", "seed", "budget", "updates", "env_steps", "config_hash"):
        assert sa[key] == sb[key]
