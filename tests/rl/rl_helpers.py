"""Helpers shared by the learner tests."""

import os
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]


def write_config(path: Path, budget: dict | None = None, train: dict | None = None, env: dict | None = None) -> Path:
    data = {"budgets": {"smoke": {"train": budget or {}}}, "train": train or {}, "env": env or {}}
    path.write_text(yaml.safe_dump(data))
    return path


def train_command(out: Path, config: Path, arch: str = "ppo", n: int = 2) -> list[str]:
    """``softarm train`` as a user types it, through the CLI entry point."""
    code = "import sys; from softarm.cli import main; sys.exit(main(sys.argv[1:]))"
    return [
        sys.executable,
        "-c",
        code,
        "train",
        "--arch",
        arch,
        "--n",
        str(n),
        "--seed",
        "0",
        "--budget",
        "smoke",
        "--out",
        str(out),
        "--config",
        str(config),
        "--no-progress",
    ]


def run_train(out: Path, config: Path, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        train_command(out, config, **kw),
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        timeout=300,
    )
