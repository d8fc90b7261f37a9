"""A copy of the unfinished trainings' progress outside their workflow directory, for a run that
outlives its machine.

A stop costs minutes (a training resumes from its newest file in ``resume/``); a lost machine
costs everything its workflow directory held. :func:`save` copies the newest valid checkpoint
of every unfinished training into a progress folder (committed with the project, say), one per
training, replacing the previous copy, and drops the copy of a training that has finished;
:func:`restore` puts them back into a workflow directory, where ``softarm train`` (and so the
workflow) resumes from them bit for bit::

    <progress>/<arch>/n<n>/seed<seed>/update_NNNNN.pt   the newest state
    <progress>/<arch>/n<n>/seed<seed>/metrics.parquet   the metric rows that went with it

What a copy does not hold: the scheduled checkpoints before it (a restored training's learning
curve starts at the restored update) and its MLflow run (a restored training opens a new one).
"""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

from softarm.atomic import atomic_write
from softarm.layout import WorkflowDir
from softarm.rl.rundir import RunDir, checkpoints_in

TRAINING = re.compile(r"(?P<arch>[a-z0-9_]+)/n(?P<n>\d+)/seed(?P<seed>\d+)")
"""A training's folder in a progress folder (and under a workflow directory's ``results/runs``)."""


def _copy(source: Path, target: Path) -> None:
    with source.open("rb") as src:
        atomic_write(target, lambda out: shutil.copyfileobj(src, out))


def _trainings(root: Path) -> list[tuple[str, str, str, Path]]:
    """(arch, n, seed, folder) of every training folder under ``root``, sorted."""
    found = []
    for folder in sorted(root.glob("*/n*/seed*")):
        match = TRAINING.fullmatch(folder.relative_to(root).as_posix())
        if folder.is_dir() and match:
            found.append((match["arch"], match["n"], match["seed"], folder))
    return found


def save(workdir: str | Path, progress: str | Path) -> list[str]:
    """Copy the newest valid checkpoint (resume or scheduled) of each unfinished training of ``workdir`` into
    ``progress`` (replacing the older copy), and remove the copies of trainings that have
    finished. Returns one line per training saved or removed."""
    from softarm.rl.checkpoint import CheckpointError, load_checkpoint

    workdir, progress = Path(workdir), Path(progress)
    runs = WorkflowDir(workdir).results / "runs"
    if not runs.is_dir():
        raise ValueError(f"--from: {workdir} holds no trainings ({runs} is not a folder)")
    done = []
    for arch, n, seed, folder in _trainings(runs):
        run, copy = RunDir(folder), progress / arch / f"n{n}" / f"seed{seed}"
        if run.read_summary() is not None:
            if copy.exists():
                shutil.rmtree(copy)
                done.append(f"removed {copy} ({arch} n={n} seed={seed} has finished)")
            continue
        for update, path in sorted([*run.checkpoints(), *run.resume_checkpoints()], reverse=True):
            try:
                load_checkpoint(path)
            except CheckpointError as err:
                print(f"softarm workflow save-progress: warning: skipping {err}", file=sys.stderr)
                continue
            if (copy / path.name).is_file():
                break  # already saved
            _copy(path, copy / path.name)
            if run.progress_metrics.is_file():
                _copy(run.progress_metrics, copy / "metrics.parquet")
            for older in copy.glob("update_*.pt"):
                if older.name != path.name:
                    older.unlink()
            done.append(f"saved {arch} n={n} seed={seed} at update {update} into {copy}")
            break
    return done


def restore(progress: str | Path, workdir: str | Path) -> list[str]:
    """Put each saved training of ``progress`` into ``workdir``'s run folder where that folder
    has no newer state and the training has not finished. Returns one line per training restored."""
    progress, workdir = Path(progress), Path(workdir)
    if not progress.is_dir():
        raise ValueError(f"--from: {progress} is not a progress folder")
    done = []
    for arch, n, seed, copy in _trainings(progress):
        saved = checkpoints_in(copy)
        if not saved:
            continue
        update, path = saved[-1]
        run = WorkflowDir(workdir).run(arch, n, seed)
        held = [u for u, _ in [*run.checkpoints(), *run.resume_checkpoints()]]
        if run.read_summary() is not None or (held and max(held) >= update):
            continue
        _copy(path, run.resume_checkpoint(update))
        if (copy / "metrics.parquet").is_file():
            _copy(copy / "metrics.parquet", run.progress_metrics)
        done.append(f"restored {arch} n={n} seed={seed} at update {update} into {run}")
    return done
