"""What a regeneration from the lake reads (config ``from_lake``), checked before any job.

With ``from_lake`` the train and evaluate rules are left out (a published folder holds no
checkpoints), so every lake partition a table or figure reads is a source file. Snakemake keeps an
output that exists when its job lacks an input no rule makes: a cell missing from the folder would
leave the old table in place and the run exit 0. :func:`check_sources` stops the run first
(``workflow/rules/common.smk``, in the real run and the dry run alike), naming the first missing one.

:func:`sources` lists what the rules consume, as ``workflow/rules/*.smk`` name it: per learned
cell (arch, n, seed, scenario) its final and mean-action episodes, per training (arch, n, seed) its
learning curve (nominal), its training metrics and its ``train_summary.json``, per baseline
(policy, n, scenario) its episodes, and ``results/config/env.yaml`` where a rule reads it; with
``study.compare`` the base directory's same trainings (episodes in every scenario, curves, training
metrics), with ``study.settings`` each setting's final episodes. The ``provenance`` table is not
required: folders published before it lack it, and the reports read it only where present.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from softarm.config import SCENARIOS as ALL_SCENARIOS
from softarm.layout import WorkflowDir


def study_folders(config: dict[str, Any]) -> list[tuple[str, Path]]:
    """The other workflow directories the study names, each with its key (relative to this one)."""
    study = config.get("study") or {}
    folders = []
    if study.get("compare"):
        folders.append(("study.compare.workdir", Path(study["compare"]["workdir"])))
    for label, workdir in (study.get("settings") or {}).items():
        if workdir is not None:
            folders.append((f"study.settings.{label}", Path(workdir)))
    return folders


def _setting_archs(config: dict[str, Any]) -> dict[str, list[str]]:
    """Each setting's workdir -> the archs its cells are read for (workflow/rules/common.smk, setting_cells)."""
    archs = {}
    for label, workdir in ((config.get("study") or {}).get("settings") or {}).items():
        if workdir is None:
            continue
        from softarm.report.observability import setting_archs  # polars and the statistics: only for a study

        try:
            wanted = setting_archs(label)
        except ValueError as err:
            raise ValueError(f"study.settings: {err}") from None
        if os.path.normpath(workdir) == ".":
            ran = [arch for arch in wanted if arch in config["grid"]["archs"]]
            if not ran:
                raise ValueError(f"study.settings: {label} is this directory, whose grid.archs run none of {wanted}")
            wanted = ran
        archs[workdir] = wanted
    return archs


def sources(config: dict[str, Any], root: str | Path = ".") -> Iterator[Path]:
    """Every file or partition folder a ``from_lake`` run of ``config`` reads, in workflow directory ``root``."""
    grid = config["grid"]
    archs, ns, seeds, scenarios = grid["archs"], sorted(grid["n"]), grid["seeds"], grid["scenarios"]
    here = WorkflowDir(root)
    trainings = [(arch, n, seed) for arch in archs for n in ns for seed in seeds]
    for table in (here.lake, here.mean_action):
        for arch, n, seed in trainings:
            for scenario in scenarios:
                yield here.cell(table, arch=arch, n=n, seed=seed, scenario=scenario)
    for policy in grid["baselines"]:
        for n in ns:
            for scenario in scenarios:
                yield here.cell(arch=policy, n=n, seed=0, scenario=scenario)
    for arch, n, seed in trainings:
        yield here.cell(here.curves, arch=arch, n=n, seed=seed, scenario="nominal")
        yield here.training(arch, n, seed)
        yield here.run(arch, n, seed).summary
    sampled = ((config.get("env") or {}).get("task") or {}).get("target_mode", "fixed") == "sampled"
    if "disturbance" in scenarios or sampled:  # the settling-time figure, the workspace analysis
        yield here.env_config
    study = config.get("study") or {}
    if study.get("compare"):
        base = WorkflowDir(Path(root) / study["compare"]["workdir"])
        for arch, n, seed in trainings:
            for scenario in ALL_SCENARIOS:  # the base's aggregates read every scenario
                yield base.cell(arch=arch, n=n, seed=seed, scenario=scenario)
            yield base.cell(base.curves, arch=arch, n=n, seed=seed, scenario="nominal")
            yield base.training(arch, n, seed)
    for workdir, setting in _setting_archs(config).items():
        folder = WorkflowDir(Path(root) / workdir)
        for arch in setting:
            for n in ns:
                for seed in seeds:
                    for scenario in scenarios:
                        yield folder.cell(arch=arch, n=n, seed=seed, scenario=scenario)


def _present(path: Path) -> bool:
    """A file, or a partition folder holding a part file (an empty folder counts no cell)."""
    if path.suffix == ".json" or path.suffix == ".yaml":
        return path.is_file()
    return path.is_dir() and any(path.rglob("*.parquet"))


def check_sources(config: dict[str, Any], root: str | Path = ".") -> None:
    """Refuse a ``from_lake`` run of ``config`` in ``root`` that lacks a study folder or a source.

    ValueError in one line, naming the study key whose folder is missing, or the first missing
    source (relative to ``root``) with how many are missing.
    """
    _setting_archs(config)  # an unknown setting, or this directory's without archs: named first
    for key, workdir in study_folders(config):
        if not (Path(root) / workdir).is_dir():
            where = Path(root).resolve()
            raise ValueError(f"{key}: {workdir} is not a folder (seen from {where}): the study reads its lake")
    paths = list(sources(config, root))
    missing = [path for path in paths if not _present(path)]
    if missing:
        first = os.path.relpath(missing[0], root)
        raise ValueError(
            f"from_lake: {first} is missing in {Path(root).resolve()} (missing: {len(missing)} of the "
            f"{len(paths)} partitions and files the grid names): a regeneration reads every cell of its grid"
        )
