"""A workflow's results as a folder to publish: what its tables and figures are made of.

The folder is itself a workflow directory: ``snakemake --directory DIR --config from_lake=true``
remakes every table and figure in it from its lake, without checkpoints or an MLflow store.
It keeps the lake's ``episodes`` and ``training`` partitions, the learning-curve and mean-action lakes, each
run's ``train_summary.json`` and training benchmark (the training-cost table), the config files
the figures read, and the tables and figures themselves. Left out: the checkpoints, the MLflow
store, the logs, and the per-step lake (5-6 MB per cell at the paper budget, more than all the
rest together), so the snapshot figure is published but not remade.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

TREES = (
    "results/lake/episodes",
    "results/lake/training",
    "results/curves/episodes",
    "results/mean_action/episodes",
    "results/config",
    "results/tables",
    "results/figures",
)
"""Folders published whole (without temporaries)."""

FILES = ("results/runs/*/*/*/train_summary.json", "benchmarks/train/*.tsv")
"""Single files published, as glob patterns."""

GITIGNORE = ".snakemake/\nlogs/\nbenchmarks/*\n!benchmarks/train/\n"
"""What a regeneration run writes into the folder beside its outputs, kept out of git."""


def _temporaries(_folder: str, names: list[str]) -> list[str]:
    """The names in a folder that are unfinished writes (softarm.atomic), never published."""
    return [name for name in names if name.endswith(".tmp")]


def publish(workdir: str | Path, out: str | Path) -> dict[str, int]:
    """Copy the publishable part of ``workdir`` into the new folder ``out``; bytes per part.

    The copy is staged beside ``out`` and renamed onto it, so ``out`` appears whole or not at all.
    """
    workdir, out = Path(workdir), Path(out)
    if not (workdir / "results/lake/episodes").is_dir():
        raise FileNotFoundError(f"--from: {workdir} has no results/lake/episodes (not a workflow directory)")
    if out.exists():
        raise ValueError(f"--out: {out} exists; publish into a new folder")
    staging = out.parent / f".{out.name}.{os.getpid()}.publish.tmp"
    shutil.rmtree(staging, ignore_errors=True)
    sizes: dict[str, int] = {}
    try:
        for tree in TREES:
            if (workdir / tree).is_dir():
                shutil.copytree(workdir / tree, staging / tree, ignore=_temporaries)
                sizes[tree] = _size(staging / tree)
        for pattern in FILES:
            sources = sorted(workdir.glob(pattern))
            for src in sources:
                dest = staging / src.relative_to(workdir)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest)
            sizes[pattern] = sum(_size(staging / src.relative_to(workdir)) for src in sources)
        (staging / ".gitignore").write_text(GITIGNORE)
        out.parent.mkdir(parents=True, exist_ok=True)
        staging.rename(out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return sizes


def _size(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
