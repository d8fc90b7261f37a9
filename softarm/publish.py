"""A workflow's results as a folder to publish: what its tables and figures are made of.

The folder is itself a workflow directory: ``snakemake --directory DIR --config from_lake=true``
remakes every table and figure in it from its lake, without checkpoints or an MLflow store.
It keeps the lake's ``episodes``, ``training`` and ``provenance`` partitions, the learning-curve
and mean-action lakes, each run's ``train_summary.json`` and training benchmark (the
training-cost table), the config files the figures read, and the tables and figures themselves.
Left out: the checkpoints, the MLflow store, the logs, and the per-step lake (5-6 MB per cell at
the paper budget, more than all the rest together), so the snapshot figure is published but not
remade. Nor Snakemake's state (``.snakemake/``, the ``.snakemake_timestamp`` in each partition
folder): run debris.

Beside them it writes ``manifest.json`` (:class:`Manifest`): the command that made the folder,
the code's commit, the configuration hash, the wall time and the machine, as data rather than
prose. The paths are :class:`softarm.layout.WorkflowDir`'s.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path

from softarm.atomic import atomic_write, write_text
from softarm.layout import DEBRIS, WorkflowDir
from softarm.rl.provenance import cpu_model

_HERE = WorkflowDir()  # the relative paths; the same inside the workflow directory and the published folder

TREES = tuple(
    str(path)
    for path in (
        _HERE.lake / "episodes",
        _HERE.lake / "training",
        _HERE.lake / "provenance",
        _HERE.curves / "episodes",
        _HERE.mean_action / "episodes",
        _HERE.config_dir,
        _HERE.tables,
        _HERE.figures,
    )
)
"""Folders published whole (without temporaries and Snakemake's timestamps)."""

DATA_TREES = TREES[:5]
"""The lakes: what :func:`add` merges into a published folder (the tables and figures are remade)."""

FILES = (str(_HERE.run("*", "*", "*").summary), str(_HERE.train_benchmark("*", "*", "*")))
"""Single files published, as glob patterns."""

GITIGNORE = ".snakemake/\n.snakemake_timestamp\nlogs/\nbenchmarks/*\n!benchmarks/train/\n"
"""What a regeneration run writes into the folder beside its outputs, kept out of git."""


def _unpublished(_folder: str, names: list[str]) -> list[str]:
    """The names in a folder that are unfinished writes (softarm.atomic) or Snakemake's state."""
    return [name for name in names if name.endswith(".tmp") or name in DEBRIS]


def _tree(root: Path) -> list[Path]:
    """``root`` and what :func:`publish` copies of it (a link listed, never followed); none if absent."""
    if not os.path.lexists(root):
        return []
    found = [root]
    for folder, dirs, files in os.walk(root):
        skipped = set(_unpublished(folder, dirs + files))
        dirs[:] = [name for name in dirs if name not in skipped]
        found += [Path(folder, name) for name in dirs + files if name not in skipped]
    return found


def _refuse_links(workdir: Path, sources: list[Path], nothing: str) -> None:
    """ValueError naming the first symbolic link among ``sources`` or the folders between ``workdir``
    and them: copied, a link planted in a workflow directory (``results/tables/x.md -> ~/.ssh/...``)
    would publish its target's contents. Checked before anything is written."""
    checked: set[Path] = set()
    for source in sources:
        path = workdir
        for part in source.relative_to(workdir).parts:
            path = path / part
            if path in checked:
                continue
            if path.is_symlink():
                raise ValueError(
                    f"--from: {path} is a symbolic link; a published folder holds its own files, not links ({nothing})"
                )
            checked.add(path)


@dataclasses.dataclass
class Manifest:
    """A published folder's provenance, ``manifest.json`` beside its results: what made it, as data.

    A field nobody recorded is None, never a guess.
    """

    command: str | None
    """The command that made the workflow directory (e.g. ``snakemake --cores 2 --configfile ...``)."""
    commit: str | None
    """The code's commit: the one the trainings recorded, when they all agree."""
    config_hash: str | None
    """The grid's configuration hash (``RunSpec.config_hash``, in each ``train_summary.json``), when
    all runs agree; runs of several configurations give None."""
    wall_time_s: float | None
    """Wall-clock seconds of the command."""
    cpu_model: str | None
    """The machine's CPU (``model name`` in /proc/cpuinfo)."""
    cpu_capability: str | None
    """``torch.backends.cpu.get_cpu_capability()``: the SIMD kernels torch ran (e.g. AVX2, AVX512)."""
    regenerate: str | None = None
    """The command that remakes the tables and figures from the published lake."""

    def write(self, folder: str | Path) -> Path:
        path = WorkflowDir(folder).manifest
        write_text(path, json.dumps(dataclasses.asdict(self), indent=2) + "\n")
        return path

    @classmethod
    def read(cls, folder: str | Path) -> Manifest:
        data = json.loads(WorkflowDir(folder).manifest.read_text())
        fields = {field.name for field in dataclasses.fields(cls)}
        return cls(**{key: value for key, value in data.items() if key in fields})


def cpu_capability() -> str | None:
    """The SIMD kernels torch selects on this machine (``torch.backends.cpu.get_cpu_capability()``)."""
    try:
        import torch

        return torch.backends.cpu.get_cpu_capability()
    except Exception:  # torch absent or too old: not recorded
        return None


def _agreed(summaries: list[dict], key: str) -> str | None:
    """The value of ``key`` that every run summary records, or None (absent, unknown or several)."""
    values = {summary.get(key) for summary in summaries}
    return values.pop() if len(values) == 1 and None not in values and "unknown" not in values else None


def manifest_of(
    workdir: str | Path, command: str | None = None, wall_time_s: float | None = None, regenerate: str | None = None
) -> Manifest:
    """The manifest of ``workdir``'s results, made on this machine: commit and configuration
    hash from its run summaries, the CPU of this machine (publish where the workflow ran)."""
    summaries = []
    for path in sorted(Path(workdir).glob(FILES[0])):
        try:
            summaries.append(json.loads(path.read_text()))
        except (OSError, ValueError):
            summaries.append({})
    return Manifest(
        command=command,
        commit=_agreed(summaries, "git_commit"),
        config_hash=_agreed(summaries, "config_hash"),
        wall_time_s=wall_time_s,
        cpu_model=cpu_model(),
        cpu_capability=cpu_capability(),
        regenerate=regenerate,
    )


def publish(
    workdir: str | Path,
    out: str | Path,
    command: str | None = None,
    wall_time_s: float | None = None,
    regenerate: str | None = None,
) -> dict[str, int]:
    """Copy the publishable part of ``workdir`` into the new folder ``out``, with its
    ``manifest.json`` (:func:`manifest_of`); bytes per part.

    The copy is staged beside ``out`` and renamed onto it, so ``out`` appears whole or not at all.
    A symbolic link in what it would copy is refused, naming it, before anything is written.
    """
    workdir, out = Path(workdir), Path(out)
    if not (WorkflowDir(workdir).lake / "episodes").is_dir():
        raise FileNotFoundError(f"--from: {workdir} has no results/lake/episodes (not a workflow directory)")
    if out.exists():
        raise ValueError(f"--out: {out} exists; publish into a new folder")
    sources = [path for tree in TREES for path in _tree(workdir / tree)]
    _refuse_links(workdir, sources + [src for pattern in FILES for src in workdir.glob(pattern)], "nothing written")
    staging = out.parent / f".{out.name}.{os.getpid()}.publish.tmp"
    shutil.rmtree(staging, ignore_errors=True)
    sizes: dict[str, int] = {}
    try:
        for tree in TREES:
            if (workdir / tree).is_dir():
                shutil.copytree(workdir / tree, staging / tree, ignore=_unpublished)
                sizes[tree] = _size(staging / tree)
        for pattern in FILES:
            sources = sorted(workdir.glob(pattern))
            for src in sources:
                dest = staging / src.relative_to(workdir)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest)
            sizes[pattern] = sum(_size(staging / src.relative_to(workdir)) for src in sources)
        (staging / ".gitignore").write_text(GITIGNORE)
        manifest_of(workdir, command, wall_time_s, regenerate).write(staging)
        out.parent.mkdir(parents=True, exist_ok=True)
        staging.rename(out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return sizes


def add(workdir: str | Path, out: str | Path, sections: Sequence[int] | None = None) -> dict[str, int]:
    """Add to the published folder ``out`` what the workflow directory ``workdir`` has and it
    lacks: lake partitions, run summaries and training benchmarks (more seeds of the same grid,
    say); returns the bytes added per part. The regeneration (``--config from_lake=true``) then
    remakes the tables and figures from both. ``workdir``'s ``results/config`` goes to
    ``results/config/added/<workdir's name>/``, so each run's settings stay on record.
    ``sections``: only the cells of these n (learners and baselines); None: every cell.

    A file that ``out`` holds already must be byte for byte ``workdir``'s: otherwise a ValueError
    names it and nothing is copied; so does a symbolic link among what it would copy. Each file is
    written whole or not at all, and a repeated ``add`` copies nothing, so an interrupted one is
    finished by running it again.
    """
    workdir, out = Path(workdir), Path(out)
    if not (WorkflowDir(workdir).lake / "episodes").is_dir():
        raise FileNotFoundError(f"--from: {workdir} has no results/lake/episodes (not a workflow directory)")
    if not (WorkflowDir(out).lake / "episodes").is_dir():
        raise FileNotFoundError(f"--out: {out} is not a published folder (no results/lake/episodes)")
    plan: list[tuple[str, Path, Path, Path | None]] = []  # (part, source, destination, temporaries' dir)
    cells = ["*"] if sections is None else [str(n) for n in sections]
    for tree in DATA_TREES:
        lake = tree.rsplit("/", 1)[0]
        for n in cells:
            for src in sorted((workdir / tree).glob(f"arch=*/n={n}/**/*.parquet")):
                if not src.name.startswith((".", "_")):  # a part file's name (softarm.lake.io)
                    plan.append((tree, src, out / src.relative_to(workdir), out / lake / ".tmp"))
    for n in cells:
        for pattern in (str(_HERE.run("*", n, "*").summary), str(_HERE.train_benchmark("*", n, "*"))):
            plan += [(pattern, src, out / src.relative_to(workdir), None) for src in sorted(workdir.glob(pattern))]
    record = _HERE.config_dir / "added" / workdir.resolve().name
    configs = sorted(WorkflowDir(workdir).config_dir.glob("*"))
    _refuse_links(workdir, [src for _, src, _, _ in plan] + configs, "nothing copied")
    for src in configs:
        if src.is_file():
            plan.append((str(_HERE.config_dir), src, out / record / src.name, None))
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
