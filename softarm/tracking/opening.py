"""Opening a store: a SQLite file that is not built yet is built under ``<file>.lock`` by one job,
in a temporary file linked into place whole, so two jobs never build its tables at once and a
kill mid-build leaves no half-built store behind."""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

from softarm.tracking.calls import STOP_GRACE_S, NoAnswer, bounded, stop_pending


def sqlite_path(uri: str) -> str | None:
    """The file of a ``sqlite:///`` store; None for any other store or an in-memory one."""
    if uri.split(":", 1)[0].lower() != "sqlite":
        return None
    path = uri.removeprefix("sqlite:///")
    return None if not path or path == ":memory:" else path


def slow_to_open(uri: str) -> bool:
    """Whether opening ``uri`` is slow work that is sure to end: building a database's tables, or any
    SQLite file (its schema check takes 3-4 s under load here, building it a minute)."""
    scheme = uri.split(":", 1)[0].split("+", 1)[0].lower()
    return scheme in ("sqlite", "postgresql", "mysql", "mssql")


def is_built(path: str | Path) -> bool:
    """Whether the SQLite store ``path`` has been built (a file, not empty)."""
    return Path(path).is_file() and Path(path).stat().st_size > 0


def _build_sqlite(path: str, seconds: float) -> None:
    """Build MLflow's tables for the SQLite store ``path`` in a temporary file beside it, then
    link that into place, within ``seconds`` (:class:`NoAnswer`); the caller holds the lock.

    A kill during the build leaves only the temporary (``.<name>.<host>-<pid>.<hex>.tmp``), which a
    later build removes once its writer is gone (:func:`softarm.atomic.temporary_is_stale`); the
    store itself appears whole or not at all. A build that outlives ``seconds`` links its file only
    where no other job's store is there yet (``os.link`` never replaces a file).
    """
    from softarm.atomic import HOST, temporary_is_stale

    target = Path(path)
    for stale in target.parent.glob(f".{target.name}.*.tmp"):
        if temporary_is_stale(stale):
            for leftover in (stale, Path(f"{stale}-journal")):
                leftover.unlink(missing_ok=True)
    tmp = target.parent / f".{target.name}.{HOST}-{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"

    def build() -> None:
        from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore
        from mlflow.tracking import MlflowClient

        uri = f"sqlite:///{tmp}"
        try:
            MlflowClient(tracking_uri=uri).search_experiments(max_results=1)  # every table, the Default experiment
            with contextlib.suppress(Exception):  # its connections, so that none writes to the temporary
                SqlAlchemyStore._engine_map.pop(uri).dispose()
            with open(tmp, "rb") as handle:
                os.fsync(handle.fileno())
            if target.is_file() and target.stat().st_size == 0:
                target.unlink()
            try:
                os.link(tmp, target)
            except FileExistsError:  # another job's store got there first: it stays
                pass
            except OSError:  # a file system without hard links
                if not target.exists():
                    os.replace(tmp, target)
            folder = os.open(target.parent, os.O_RDONLY)
            try:
                os.fsync(folder)
            finally:
                os.close(folder)
        finally:
            for leftover in (tmp, Path(f"{tmp}-journal")):
                leftover.unlink(missing_ok=True)

    bounded(build, seconds)


@contextlib.contextmanager
def opening(uri: str, seconds: float) -> Iterator[None]:
    """While this process opens a SQLite store, hold ``<file>.lock`` if the file is not built yet,
    and build it (:func:`_build_sqlite`); other stores need no lock.

    MLflow builds and migrates a new file's tables with no lock of its own, and two jobs doing it
    at once leave one with "duplicate column name" (it takes a minute under load here). So every
    opening first takes the lock (it waits while another job builds the file), and keeps it only
    to build a file that is missing or empty; the openings of a built store (3-4 s each under
    load) then run side by side. ``flock`` never meets SQLite's own ``fcntl`` locks. Waiting and
    building are bounded by ``seconds``, and by ``STOP_GRACE_S`` once a stop is pending (:class:`NoAnswer`).
    """
    path = sqlite_path(uri)
    if path is None:
        yield
        return
    with open(f"{path}.lock", "a") as handle:
        deadline, stopping = time.monotonic() + seconds, False
        while True:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                now = time.monotonic()
                if not stopping and stop_pending():
                    stopping, deadline = True, min(deadline, now + STOP_GRACE_S)
                if now >= deadline:
                    raise NoAnswer(
                        "a stop signal came while another job was opening it"
                        if stopping
                        else f"another job has been opening it for over {seconds:.0f} s"
                    ) from None
                time.sleep(0.05)
        try:
            if not is_built(path):
                _build_sqlite(path, deadline - time.monotonic())
            fcntl.flock(handle, fcntl.LOCK_UN)  # built: the openings run side by side
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
