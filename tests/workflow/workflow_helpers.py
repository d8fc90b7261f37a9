"""Running the Snakemake workflow in a temporary copy of the repository's workflow files."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
WORKFLOW_FILES = ("Snakefile", "config.yaml", "workflow", "envs", "profiles")


def copy_workflow(dest: Path) -> Path:
    for name in WORKFLOW_FILES:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, dest / name)
        else:
            shutil.copy(src, dest / name)
    return dest


def snakemake(workdir: Path, *args: str, overrides: dict | None = None, timeout: int = 600):
    """Run snakemake in ``workdir`` (softarm on PATH); ``overrides`` is merged over config.yaml."""
    cmd = [str(BIN / "snakemake"), *args]
    if overrides is not None:
        (workdir / "override.yaml").write_text(yaml.safe_dump(overrides))
        cmd += ["--configfile", "config.yaml", "override.yaml"]
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    return subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True, timeout=timeout)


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


def assert_stopped_before_any_job(result: subprocess.CompletedProcess, expected: list[str], workdir: Path) -> None:
    """The run failed, its output names every ``expected`` text, and no job ran or wrote results."""
    assert result.returncode != 0
    output = result.stdout + result.stderr
    for text in expected:
        assert text in output
    assert "Job stats" not in output
    assert not (workdir / "results").exists()
