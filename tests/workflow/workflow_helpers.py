"""Running the Snakemake workflow in a temporary copy of the repository's workflow files."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from functools import cache
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
WORKFLOW_FILES = ("Snakefile", "config.yaml", "workflow", "envs", "profiles")
# The suite's one real workflow run (tests/workflow/conftest.py, `workflow_run`): n = 2 and 8 with
# both archs, every scenario and both baselines run every rule of `rule all` (render at n = 8)
# in under half the full smoke grid's jobs. 40 updates with checkpoints at 20 and 40 is the Slurm
# test's budget, so its n = 2 cells are that test's local reference (a cell's outputs depend on
# its own settings, not on the rest of the grid).
SHARED_UPDATES, SHARED_EVERY = 40, 20
SHARED_RUN = {
    "budget": "smoke",
    "grid": {
        "archs": ["ppo", "mappo"],
        "n": [2, 8],
        "seeds": [0],
        "scenarios": ["nominal", "disturbance", "actuator_failure"],
        "baselines": ["random", "scripted"],
    },
    "budgets": {"smoke": {"train": {"updates": SHARED_UPDATES, "checkpoint_every": SHARED_EVERY}}},
}


def copy_workflow(dest: Path) -> Path:
    for name in WORKFLOW_FILES:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, dest / name)
        else:
            shutil.copy(src, dest / name)
    return dest


@cache
def _failing_scontrol_dir() -> Path:
    """A folder whose ``scontrol`` fails at once. Snakemake's Slurm plugin runs
    `scontrol show config` whenever snakemake starts, and where a Slurm client is installed but
    no controller answers (after the Slurm tests stop theirs) that call waits 9 s to time out."""
    folder = Path(tempfile.mkdtemp(prefix="softarm-no-slurm-"))
    (folder / "scontrol").write_text("#!/bin/sh\nexit 1\n")
    (folder / "scontrol").chmod(0o755)
    return folder


def workflow_env() -> dict[str, str]:
    """The environment of a local (not Slurm) workflow run: softarm on PATH, no Slurm probe."""
    path = os.pathsep.join([str(_failing_scontrol_dir()), str(BIN), os.environ.get("PATH", "")])
    return {**os.environ, "PATH": path}


def snakemake(workdir: Path, *args: str, overrides: dict | None = None, timeout: int = 600):
    """Run snakemake locally in ``workdir``; ``overrides`` is merged over config.yaml."""
    cmd = [str(BIN / "snakemake"), *args]
    if overrides is not None:
        (workdir / "override.yaml").write_text(yaml.safe_dump(overrides))
        cmd += ["--configfile", "config.yaml", "override.yaml"]
    return subprocess.run(cmd, cwd=workdir, env=workflow_env(), capture_output=True, text=True, timeout=timeout)


def checked_config(*configfiles: Path, config: tuple[str, ...] = (), base: Path = REPO / "config.yaml") -> dict:
    """What the Snakefile and workflow/rules/common.smk do with the config before any job, in
    process: ``base``, each ``--configfile`` and the ``--config`` entries merged as Snakemake merges
    them, numbers resolved, the schema (filling its defaults), each file read again strictly, then
    softarm's checks. Raises what would stop the run; returns the config the rules read."""
    from snakemake.cli import parse_config
    from snakemake.common.configfile import load_configfile
    from snakemake.utils import update_config, validate

    from softarm.configcheck import validate_workflow_config
    from softarm.configfile import load_config, resolve_scalars

    overrides = {}
    for path in configfiles:
        update_config(overrides, load_configfile(path))
    update_config(overrides, parse_config(list(config)))
    merged = load_configfile(base)
    update_config(merged, overrides)
    merged = resolve_scalars(merged)
    validate(merged, schema=str(REPO / "workflow/schemas/config.schema.yaml"))
    for path in (*configfiles, base):
        load_config(path)
    validate_workflow_config(merged)
    return merged


def plant_sources(root: Path, config: dict) -> None:
    """What a published folder holds for ``config`` (softarm.regeneration.sources), so that a
    ``from_lake`` dry run in ``root`` finds every source: an empty part file in each partition
    folder that has none (a dry run reads none), ``{}`` in each file that is absent."""
    from softarm.regeneration import sources

    for path in sources(config, root):
        if path.suffix in (".json", ".yaml"):
            path.parent.mkdir(parents=True, exist_ok=True)
            if not path.exists():
                path.write_text("{}\n")
        else:
            path.mkdir(parents=True, exist_ok=True)
            if not any(path.rglob("*.parquet")):
                (path / "part-0.parquet").touch()


def job_counts(output: str) -> dict[str, int]:
    """The 'Job stats' table of a (dry) run: rule -> jobs; empty when nothing is to be done."""
    counts = {}
    if "Job stats:" not in output:
        return counts
    table = output.split("Job stats:", 1)[1]
    for line in table.splitlines()[3:]:
        match = re.fullmatch(r"\s*(\w+)\s+(\d+)\s*", line)
        if not match or match.group(1) == "total":
            break
        counts[match.group(1)] = int(match.group(2))
    return counts


def assert_refused(error: Exception, expected: list[str]) -> None:
    """``error`` names every ``expected`` text; softarm's own errors (ValueError) in one line."""
    message = str(error)
    for text in expected:
        assert text in message
    if isinstance(error, ValueError):
        assert "\n" not in message, message


def assert_stopped_before_any_job(result: subprocess.CompletedProcess, expected: list[str], workdir: Path) -> None:
    """The run failed, its output names every ``expected`` text, and no job ran or wrote results."""
    assert result.returncode != 0
    output = result.stdout + result.stderr
    for text in expected:
        assert text in output
    assert "Job stats" not in output
    assert not (workdir / "results").exists()
