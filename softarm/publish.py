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

from softarm.atomic import atomic_write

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

DATA_TREES = TREES[:4]
"""The lakes: what :func:`add` merges into a published folder (the tables and figures are remade)."""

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


def add(workdir: str | Path, out: str | Path) -> dict[str, int]:
    """Add to the published folder ``out`` what the workflow directory ``workdir`` has and it
    lacks: lake partitions, run summaries and training benchmarks (more seeds of the same grid,
    say); returns the bytes added per part. The regeneration (``--config from_lake=true``) then
    remakes the tables and figures from both. ``workdir``'s ``results/config`` goes to
    ``results/config/added/<workdir's name>/``, so each run's settings stay on record.

    A file that ``out`` holds already must be byte for byte ``workdir``'s: otherwise a ValueError
    names it and nothing is copied. Each file is written whole or not at all, and a repeated
    ``add`` copies nothing, so an interrupted one is finished by running it again.
    """
    workdir, out = Path(workdir), Path(out)
    if not (workdir / "results/lake/episodes").is_dir():
        raise FileNotFoundError(f"--from: {workdir} has no results/lake/episodes (not a workflow directory)")
    if not (out / "results/lake/episodes").is_dir():
        raise FileNotFoundError(f"--out: {out} is not a published folder (no results/lake/episodes)")
    plan: list[tuple[str, Path, Path, Path | None]] = []  # (part, source, destination, temporaries' dir)
    for tree in DATA_TREES:
        lake = tree.rsplit("/", 1)[0]
        for src in sorted((workdir / tree).rglob("*.parquet")) if (workdir / tree).is_dir() else []:
            if not src.name.startswith((".", "_")):  # a part file's name (softarm.lake.io)
                plan.append((tree, src, out / src.relative_to(workdir), out / lake / ".tmp"))
    for pattern in FILES:
        plan += [(pattern, src, out / src.relative_to(workdir), None) for src in sorted(workdir.glob(pattern))]
    record = Path("results/config/added") / workdir.resolve().name
    for src in sorted((workdir / "results/config").glob("*")):
        if src.is_file():
            plan.append(("results/config", src, out / record / src.name, None))
    conflicts = [dest for _, src, dest, _ in plan if dest.exists() and dest.read_bytes() != src.read_bytes()]
    if conflicts:
        raise ValueError(
            f"--out: {conflicts[0]} exists with other content ({len(conflicts)} such files); nothing copied"
        )
    sizes: dict[str, int] = {}
    for part, src, dest, temp_dir in plan:
        if dest.exists():
            continue
        data = src.read_bytes()
        if temp_dir is not None:
            temp_dir.mkdir(parents=True, exist_ok=True)
        atomic_write(dest, lambda handle, data=data: handle.write(data), temp_dir=temp_dir)
        sizes[part] = sizes.get(part, 0) + len(data)
    return sizes


def _size(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
