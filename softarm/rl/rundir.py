"""The folder of one training run: the only code that knows its layout.

::

    <root>/
      checkpoints/update_NNNNN.pt  scheduled checkpoints (every checkpoint_every updates and the
                                   last): what the evaluators read, the same files however often
                                   the run was interrupted
      resume/update_NNNNN.pt       the newest state: a hard link to the newest scheduled checkpoint,
                                   or a wall-time / SIGTERM checkpoint in between
      resume/metrics.parquet       the metrics of the updates so far (kept with the newest state)
      metrics.parquet              one row per update, written when the run is done
      train_summary.json           what the run did (updates, steps, wall time, MLflow run id)
      tracking.json                the MLflow run and store, so a resumed run reopens its run
      stale/                       the files of a run of another configuration, set aside
      train.lock                   held (flock) by the training writing the folder; its pid inside

The workflow declares only the final checkpoint as an output, so Snakemake never deletes
``resume/`` and a rerun continues from it. Every file is written whole or not at all
(:func:`softarm.atomic.atomic_write`). The checkpoints' format is :mod:`softarm.rl.checkpoint`'s.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from softarm.atomic import atomic_write, check_stays_inside

CHECKPOINT_NAME = re.compile(r"update_(\d{5,})\.pt")
RUN_FILES = ("checkpoints", "resume", "metrics.parquet", "train_summary.json", "tracking.json")
"""Everything a run writes into its folder (what :meth:`RunDir.set_aside` moves)."""


def checkpoints_in(folder: Path) -> list[tuple[int, Path]]:
    """(update, path) of every ``update_NNNNN.pt`` in ``folder``, oldest first (none if it is absent)."""
    if not folder.is_dir():
        return []
    return sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := CHECKPOINT_NAME.fullmatch(p.name)))


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _write_json(path: Path, data: dict[str, Any]) -> None:
    atomic_write(path, lambda f: f.write((json.dumps(data, indent=2, allow_nan=True) + "\n").encode()))


def _write_metrics(path: Path, rows: list[dict[str, float]]) -> None:
    """``rows`` (one per update) as Parquet with the lake's :data:`TRAINING` columns, checked, atomically."""
    import polars as pl

    from softarm.lake.schema import TRAINING, check_table

    schema = pl.from_arrow(TRAINING.schema.empty_table()).schema
    frame = pl.DataFrame({c: [row[c] for row in rows] for c in schema}, schema=schema)
    check_table(TRAINING, frame.to_arrow())
    atomic_write(path, lambda f: frame.write_parquet(f))


class RunDir:
    """The paths of one run folder (module docstring) and the reading and writing of its files.

    ``root`` may be a pattern such as ``results/runs/{arch}/n{n}/seed{seed}``: the paths are
    then patterns too (the workflow's rules use them so).
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @classmethod
    def of_checkpoint(cls, path: str | Path) -> RunDir:
        """The run folder a scheduled checkpoint ``root/checkpoints/update_NNNNN.pt`` belongs to."""
        return cls(Path(path).parent.parent)

    def __repr__(self) -> str:
        return f"RunDir({str(self.root)!r})"

    def __str__(self) -> str:
        return str(self.root)

    @property
    def checkpoint_dir(self) -> Path:
        return self.root / "checkpoints"

    @property
    def resume_dir(self) -> Path:
        return self.root / "resume"

    @property
    def metrics(self) -> Path:
        """The final ``metrics.parquet`` (one row per update)."""
        return self.root / "metrics.parquet"

    @property
    def progress_metrics(self) -> Path:
        """``resume/metrics.parquet``: the rows of the updates so far, kept with the newest state."""
        return self.resume_dir / "metrics.parquet"

    @property
    def summary(self) -> Path:
        return self.root / "train_summary.json"

    @property
    def tracking(self) -> Path:
        return self.root / "tracking.json"

    @property
    def stale_dir(self) -> Path:
        return self.root / "stale"

    @property
    def lock_file(self) -> Path:
        return self.root / "train.lock"

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the folder for one writer: an exclusive ``flock`` on ``train.lock``, taken before
        anything else is written (the folder itself is made only where no link leads it, or its
        ``checkpoints/`` or ``resume/``, out of the working directory). The kernel releases it when
        the process ends, however it ends, so a run killed by SIGKILL resumes. ValueError names the
        pid of the training holding it.
        """
        for folder in (self.root, self.checkpoint_dir, self.resume_dir):  # what a training writes into
            check_stays_inside(folder)
        self.root.mkdir(parents=True, exist_ok=True)
        # The lock is the file's inode: it is never replaced or removed (atomic_write would give a
        # second writer a fresh inode to lock), and only its pid is rewritten, in place.
        fd = os.open(self.lock_file, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)  # a planted link: ELOOP
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
                who = f"pid {holder}" if holder.isdigit() else "another process"
                raise ValueError(f"run folder {self.root} in use by {who}") from None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            yield
        finally:
            os.close(fd)

    def checkpoint(self, update: int) -> Path:
        """The scheduled checkpoint after ``update`` updates."""
        return self.checkpoint_dir / f"update_{update:05d}.pt"

    def resume_checkpoint(self, update: int) -> Path:
        """The newest-state checkpoint after ``update`` updates."""
        return self.resume_dir / f"update_{update:05d}.pt"

    def checkpoints(self) -> list[tuple[int, Path]]:
        """(update, path) of every scheduled checkpoint, oldest first."""
        return checkpoints_in(self.checkpoint_dir)

    def resume_checkpoints(self) -> list[tuple[int, Path]]:
        """(update, path) of every checkpoint in ``resume/``, oldest first."""
        return checkpoints_in(self.resume_dir)

    def newest_valid_checkpoint(self) -> dict[str, Any] | None:
        """The payload of the newest readable checkpoint in ``checkpoints/`` or ``resume/``
        (damaged newer ones are reported and skipped); None if there is none."""
        from softarm.rl.checkpoint import CheckpointError, load_checkpoint

        found = sorted([*self.checkpoints(), *self.resume_checkpoints()], key=lambda item: item[0])
        for _, path in reversed(found):
            try:
                return load_checkpoint(path)
            except CheckpointError as err:
                print(f"softarm train: warning: skipping {err}", file=sys.stderr)
        return None

    def prune_resume(self, keep: int) -> None:
        """Delete the checkpoints in ``resume/`` older than update ``keep``."""
        for update, path in self.resume_checkpoints():
            if update < keep:
                path.unlink(missing_ok=True)

    def remove_stale_temp_files(self) -> None:
        """Delete the temp files a killed :func:`atomic_write` or link left in the checkpoint folders."""
        for folder in (self.checkpoint_dir, self.resume_dir):
            if folder.is_dir():
                for tmp in [*folder.glob(".update_*.tmp"), *folder.glob(".metrics.parquet.*.tmp")]:
                    tmp.unlink(missing_ok=True)

    def set_aside(self) -> Path:
        """Move the run's files to ``stale/`` (replacing an older set aside there); returns ``stale/``."""
        stale = self.stale_dir
        shutil.rmtree(stale, ignore_errors=True)
        stale.mkdir()
        for name in RUN_FILES:
            if (self.root / name).exists():
                os.replace(self.root / name, stale / name)
        return stale

    def read_summary(self) -> dict[str, Any] | None:
        """``train_summary.json``, or None when it is absent or unreadable."""
        return _read_json(self.summary)

    def write_summary(self, summary: dict[str, Any]) -> None:
        _write_json(self.summary, summary)

    def read_tracking(self) -> dict[str, Any]:
        """``tracking.json`` (``run_id``, ``tracking_uri``), empty when absent. An empty, damaged or
        non-mapping one (a kill mid-write by an older version, a hand edit) is reported, naming it,
        and read as absent: it only names the MLflow run to reopen, so resuming must not stop on it."""
        if not self.tracking.is_file():
            return {}
        data = _read_json(self.tracking)
        if data is None:
            print(
                f"softarm: warning: {self.tracking} is not a JSON mapping; read as absent (a new MLflow run)",
                file=sys.stderr,
            )
            return {}
        return data

    def write_tracking(self, run_id: str | None, tracking_uri: str) -> None:
        _write_json(self.tracking, {"run_id": run_id, "tracking_uri": tracking_uri})

    def write_progress(self, rows: list[dict[str, float]]) -> None:
        """``resume/metrics.parquet``: the rows of the updates so far."""
        _write_metrics(self.progress_metrics, rows)

    def write_metrics(self, rows: list[dict[str, float]]) -> None:
        """The final ``metrics.parquet``: one row per update."""
        _write_metrics(self.metrics, rows)

    def read_metrics(self):
        """The final ``metrics.parquet`` as a polars DataFrame (OSError/polars errors if absent or damaged)."""
        import polars as pl

        return pl.read_parquet(self.metrics)

    def read_progress_timings(self) -> dict[int, dict[str, float]]:
        """The wall-clock columns of an earlier attempt's rows (``resume/metrics.parquet``), by update;
        empty if absent or damaged (timings are not reproducible anyway, so nothing else is lost)."""
        if not self.progress_metrics.is_file():
            return {}
        import polars as pl

        from softarm.lake.schema import TRAINING_TIMING_COLUMNS

        try:
            frame = pl.read_parquet(self.progress_metrics, columns=["update", *TRAINING_TIMING_COLUMNS])
        except Exception:
            return {}
        return {row["update"]: row for row in frame.iter_rows(named=True)}

    def mlflow_run_id(self) -> str | None:
        """The MLflow run id the training recorded in its summary (None if absent)."""
        return (self.read_summary() or {}).get("mlflow_run_id")
