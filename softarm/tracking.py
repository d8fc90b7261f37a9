"""MLflow tracking that never stops a training run or an evaluation.

One MLflow run per training (experiment ``softarm``), and one per evaluation nested under its
training run (:func:`log_cell_summary`, :func:`log_evaluation`). The store defaults to
``sqlite:///<cwd>/mlflow.db`` (so ``mlflow ui`` in the workflow root shows the runs);
``MLFLOW_TRACKING_URI`` overrides it; on a cluster, ``http://HOST:PORT`` of an ``mlflow server``.
Every store call runs in a helper thread and is retried with backoff for at most ``timeout_s``
(two jobs on one SQLite file lock each other briefly, but MLflow waits 20 s per statement on a
held lock and an HTTP store may not answer at all; opening a SQLite store that is not built yet
holds ``<file>.lock``, so two jobs never build its tables at once); if the store stays unusable,
:class:`Tracker` prints one warning and turns itself off; the caller's Parquet files keep the
metrics, and ``softarm lake log-mlflow`` logs them later (:func:`ensure_training_run`).

That one warning is all a job log gets: what MLflow, SQLAlchemy and alembic log from the store
threads (a traceback per failed statement when a database goes away mid-run) is dropped. A new
SQLite store is built under a temporary name and linked into place whole, so a job killed while
building it (a minute under load) leaves no half-built store behind. SIGTERM or SIGINT during a
store call (an opening that waits for a locked store included) ends it within ``STOP_GRACE_S``.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import math
import os
import random
import re
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

EXPERIMENT = "softarm"
# Without a kind, `mlflow ui` (3.x) opens the experiment on its GenAI overview instead of the runs.
EXPERIMENT_TAGS = {"mlflow.experimentKind": "custom_model_development"}
T = TypeVar("T")


def default_tracking_uri() -> str:
    return os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{Path.cwd() / 'mlflow.db'}"


def flatten(values: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested mapping -> {"a.b": "value"} (MLflow params are flat strings)."""
    flat: dict[str, str] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat |= flatten(value, f"{name}.")
        else:
            flat[name] = str(value)
    return flat


STORE_THREAD = "softarm-mlflow"
"""The name of the threads store calls run in (:func:`_bounded`)."""
STOP_GRACE_S = 5.0
"""Most seconds a store call goes on once SIGTERM or SIGINT is pending: then it is given up (one
warning, tracking off) and the signal acts, well within Slurm's default KillWait of 30 s."""
_DEFERRED = (signal.SIGTERM, signal.SIGINT)


_held: list[list[int]] = []
"""The signals each :func:`_signals_deferred` block in progress has caught, innermost last."""


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGTERM/SIGINT until the block ends, so a kill never interrupts a store transaction
    (one cut short would keep its SQLite lock and block the final status update); the waits in
    the block end early once one has come (:func:`_stop_pending`).

    The block's own handlers only note a signal, and it goes to the handlers in place when the
    block ends (the trainer's checkpoint-and-stop, or the default: the process ends). Python runs
    handlers in the main thread whichever thread the kernel gave the signal to, so this holds in a
    process of many threads, where blocking the signal in the main thread would not.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {}
    for signum in _DEFERRED:
        handler = signal.getsignal(signum)
        if handler is not None:  # None: a handler not installed from Python, left as it is
            previous[signum] = signal.signal(signum, lambda signum, frame: caught.append(signum))
    _held.append(caught)
    try:
        yield
    finally:
        _held.pop()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for signum in dict.fromkeys(caught):
            signal.raise_signal(signum)


_stop_checks: list[Callable[[], bool]] = []
"""The ``stopping`` of each :class:`Tracker` whose store call is in progress."""


def _stop_pending() -> bool:
    """Whether SIGTERM or SIGINT came while :func:`_signals_deferred` holds them, or the caller of
    the store call in progress was told to stop before (its ``Tracker.stopping``)."""
    return any(_held) or any(check() for check in _stop_checks)


def _pause(seconds: float) -> None:
    """Sleep ``seconds``, or until a stop signal is pending."""
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0 and not _stop_pending():
        time.sleep(min(0.05, left))


class _QuietStoreThreads(logging.Filter):
    """Drops the records logged from a store thread: the Tracker's one warning reports the failure."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.threadName.startswith(STORE_THREAD)


_QUIET = _QuietStoreThreads()
_NOISY = ("mlflow", "sqlalchemy", "alembic", "huey", "urllib3", "requests")


def _quiet_store_threads() -> None:
    """Put :data:`_QUIET` on every handler a record of MLflow, SQLAlchemy, alembic or urllib3 can
    reach: theirs (MLflow gives them its own), the root logger's and logging's last resort.

    MLflow logs each failed statement with a traceback (``SQLAlchemy database error``), and a
    call is retried: a database gone mid-run wrote hundreds of lines to a job's log. Records
    from other threads (the job's own) pass."""
    loggers = [logging.getLogger(), *(logging.getLogger(name) for name in _NOISY)]
    loggers += [
        logger
        for name, logger in list(logging.Logger.manager.loggerDict.items())
        if isinstance(logger, logging.Logger) and name.split(".", 1)[0] in _NOISY
    ]
    for handler in {id(h): h for h in [logging.lastResort, *(h for lg in loggers for h in lg.handlers)] if h}.values():
        if _QUIET not in handler.filters:
            handler.addFilter(_QUIET)


def ensure_experiment(client) -> str:
    """The id of the experiment ``softarm``, created (or given its tags) on first use."""
    experiment = client.get_experiment_by_name(EXPERIMENT)
    if experiment is None:
        try:
            return client.create_experiment(EXPERIMENT, tags=EXPERIMENT_TAGS)
        except Exception:  # another job created it first
            experiment = client.get_experiment_by_name(EXPERIMENT)
            if experiment is None:
                raise
    for key, value in EXPERIMENT_TAGS.items():
        if experiment.tags.get(key) != value:
            client.set_experiment_tag(experiment.experiment_id, key, value)
    return experiment.experiment_id


class _NoAnswer(Exception):
    pass


def _bounded(fn: Callable[[], T], seconds: float) -> T:
    """``fn()`` in a daemon thread, waited for at most ``seconds`` (then :class:`_NoAnswer`), and
    at most ``STOP_GRACE_S`` once SIGTERM or SIGINT is pending.

    SIGTERM/SIGINT are held meanwhile (:func:`_signals_deferred`), so a kill never cuts a store
    transaction short; a thread left behind by a timeout ends with the process.
    """
    outcome: dict[str, Any] = {}

    def target() -> None:
        try:
            outcome["value"] = fn()
        except BaseException as err:
            outcome["error"] = err

    stopping = False
    with _signals_deferred():
        worker = threading.Thread(target=target, name=STORE_THREAD, daemon=True)
        worker.start()
        deadline = time.monotonic() + max(seconds, 0.0)
        while worker.is_alive():
            now = time.monotonic()
            if not stopping and _stop_pending():
                stopping, deadline = True, min(deadline, now + STOP_GRACE_S)
            if now >= deadline:
                break
            worker.join(min(0.05, deadline - now))
    if worker.is_alive():
        raise _NoAnswer("a stop signal came first" if stopping else f"no answer within {seconds:.0f} s")
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def _reason(err: Exception) -> str:
    """One short line for the warning: the error's first sentence, or what a network error means."""
    text = " ".join(str(err).split())
    text = re.sub(r"^\(raised as a result of [^)]*\) ", "", text)  # SQLAlchemy's preface to the error
    for marker, meaning in (
        ("Connection refused", "connection refused"),
        ("timed out", "no answer in time"),
        ("Name or service not known", "unknown host"),
    ):
        if marker in text:
            return f"{meaning}: {text[:120]}..."
    first = text.split(". ", 1)[0] or type(err).__name__
    return first if len(first) <= 240 else first[:240].rsplit(" ", 1)[0] + " ..."


def _sqlite_path(uri: str) -> str | None:
    """The file of a ``sqlite:///`` store; None for any other store or an in-memory one."""
    if uri.split(":", 1)[0].lower() != "sqlite":
        return None
    path = uri.removeprefix("sqlite:///")
    return None if not path or path == ":memory:" else path


def _slow_to_open(uri: str) -> bool:
    """Whether opening ``uri`` is slow work that is sure to end: building a database's tables, or any
    SQLite file (its schema check takes 3-4 s under load here, building it a minute)."""
    scheme = uri.split(":", 1)[0].split("+", 1)[0].lower()
    return scheme in ("sqlite", "postgresql", "mysql", "mssql")


def _built(path: str | Path) -> bool:
    return Path(path).is_file() and Path(path).stat().st_size > 0


def _build_sqlite(path: str, seconds: float) -> None:
    """Build MLflow's tables for the SQLite store ``path`` in a temporary file beside it, then
    link that into place, within ``seconds`` (:class:`_NoAnswer`); the caller holds the lock.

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

    _bounded(build, seconds)


@contextlib.contextmanager
def _opening(uri: str, seconds: float) -> Iterator[None]:
    """While this process opens a SQLite store, hold ``<file>.lock`` if the file is not built yet,
    and build it (:func:`_build_sqlite`); other stores need no lock.

    MLflow builds and migrates a new file's tables with no lock of its own, and two jobs doing it
    at once leave one with "duplicate column name" (it takes a minute under load here). So every
    opening first takes the lock (it waits while another job builds the file), and keeps it only
    to build a file that is missing or empty; the openings of a built store (3-4 s each under
    load) then run side by side. ``flock`` never meets SQLite's own ``fcntl`` locks. Waiting and
    building are bounded by ``seconds``, and by ``STOP_GRACE_S`` once a stop is pending (:class:`_NoAnswer`).
    """
    path = _sqlite_path(uri)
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
                if not stopping and _stop_pending():
                    stopping, deadline = True, min(deadline, now + STOP_GRACE_S)
                if now >= deadline:
                    raise _NoAnswer(
                        "a stop signal came while another job was opening it"
                        if stopping
                        else f"another job has been opening it for over {seconds:.0f} s"
                    ) from None
                time.sleep(0.05)
        try:
            if not _built(path):
                _build_sqlite(path, deadline - time.monotonic())
            fcntl.flock(handle, fcntl.LOCK_UN)  # built: the openings run side by side
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


class Tracker:
    """A best-effort MLflow run: :meth:`start`, :meth:`log_metrics` (buffered), :meth:`flush`, :meth:`finish`."""

    def __init__(
        self,
        uri: str | None = None,
        attempts: int = 6,
        backoff_s: float = 0.25,
        flush_every_s: float = 30.0,
        fallback: str = "training goes on, metrics are in metrics.parquet",
        timeout_s: float = 10.0,
        open_timeout_s: float = 120.0,
    ) -> None:
        # MLflow's own HTTP retries take minutes; this class retries within its time bound instead.
        os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
        os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", str(max(1, math.ceil(timeout_s))))
        self.uri = uri or default_tracking_uri()
        self.attempts = attempts
        self.backoff_s = backoff_s
        self.timeout_s = timeout_s
        """Most seconds one store call (its retries included) may take."""
        self.open_timeout_s = open_timeout_s
        """Most seconds opening a SQLite or database store may take (waiting for another job's opening included)."""
        self.run_id: str | None = None
        self.enabled = True
        self._client = None
        self._pending: list[tuple[str, float, int]] = []
        self._jitter = random.Random()
        self.flush_every_s = flush_every_s
        self.fallback = fallback
        """What the one warning says happens instead when the store is unusable."""
        self.stopping: Callable[[], bool] = lambda: False
        """Whether the caller has been told to stop (a trainer's SIGTERM, caught before a store call):
        then each store call, as under a signal that comes during it, gets ``STOP_GRACE_S`` at most."""
        self._last_flush = time.monotonic()

    def _call(self, what: str, fn: Callable[[], T]) -> T | None:
        """``fn()`` on the store (opened first if need be), its retries, waits and failures bounded;
        SIGTERM/SIGINT are held meanwhile and end it within ``STOP_GRACE_S``."""
        if not self.enabled:
            return None
        import mlflow.tracking  # noqa: F401 - imported before the signals are held (seconds under load)

        _quiet_store_threads()
        _stop_checks.append(self.stopping)
        try:
            with _signals_deferred():
                return self._call_held(what, fn)
        finally:
            _stop_checks.remove(self.stopping)

    def _call_held(self, what: str, fn: Callable[[], T]) -> T | None:
        if self._client is not None:
            return self._retried(what, fn, self.timeout_s)
        try:
            with _opening(self.uri, self.open_timeout_s):
                bound = self.open_timeout_s if _slow_to_open(self.uri) else self.timeout_s
                return self._retried(what, fn, bound)
        except Exception as err:  # the lock file (no folder for it, held too long), or building the store
            return self._give_up(what, err)

    def _retried(self, what: str, fn: Callable[[], T], bound: float) -> T | None:
        """``fn()`` (the client opened first if need be), retried with backoff for at most ``bound`` seconds."""
        from mlflow.exceptions import MlflowException
        from mlflow.tracking import MlflowClient

        deadline = time.monotonic() + bound
        for attempt in range(self.attempts):
            try:
                if self._client is None:
                    self._client = _bounded(lambda: MlflowClient(tracking_uri=self.uri), deadline - time.monotonic())
                return _bounded(fn, deadline - time.monotonic())
            except Exception as err:
                # An unknown URI scheme never gets better; nothing else is worth retrying past the bound.
                permanent = (
                    self._client is None
                    and isinstance(err, MlflowException)
                    and err.error_code == "INVALID_PARAMETER_VALUE"
                )
                pause = self.backoff_s * 2**attempt * (1 + self._jitter.random())
                if (
                    permanent
                    or isinstance(err, _NoAnswer)
                    or attempt == self.attempts - 1
                    or time.monotonic() + pause >= deadline
                    or _stop_pending()
                ):
                    return self._give_up(what, err)
                _pause(pause)
        return None

    def _give_up(self, what: str, err: Exception) -> None:
        """The one warning; tracking is off from here on."""
        print(
            f"softarm: warning: MLflow store {self.uri} unusable ({what}: {_reason(err)}); {self.fallback}",
            file=sys.stderr,
        )
        self.enabled = False

    def _get_client(self):
        """The store's client; only inside a function given to :meth:`_call`, which opens it."""
        return self._client

    def open_experiment(self) -> str | None:
        """Create the experiment (or give an existing one its tags); its id, or None when tracking is off."""
        return self._call("open experiment", lambda: ensure_experiment(self._get_client()))

    def start(
        self, run_name: str, params: Mapping[str, Any], tags: Mapping[str, str], run_id: str | None = None
    ) -> str | None:
        """Open a new run (or reopen ``run_id`` on resume); returns its id, or None when tracking is off."""

        def open_run() -> str:
            client = self._get_client()
            if run_id is not None:
                client.update_run(run_id, status="RUNNING")
                return run_id
            run = client.create_run(ensure_experiment(client), run_name=run_name, tags=dict(tags))
            return run.info.run_id

        self.run_id = self._call("start run", open_run)
        if self.run_id is not None and run_id is None:
            self._log_params(flatten(params))
        return self.run_id

    def _log_params(self, params: dict[str, str]) -> None:
        from mlflow.entities import Param

        items = [Param(k, v) for k, v in sorted(params.items())]
        for start in range(0, len(items), 100):
            chunk = items[start : start + 100]
            # Bind this chunk: a call that outlives its time bound runs on in its thread.
            self._call("log params", lambda chunk=chunk: self._get_client().log_batch(self.run_id, params=chunk))

    def log_metrics(self, metrics: Mapping[str, float], step: int) -> None:
        """Buffer one step's metrics, sent every ``flush_every_s`` (non-finite values are skipped)."""
        if self.enabled and self.run_id is not None:
            self._pending += [(k, float(v), step) for k, v in metrics.items() if math.isfinite(v)]
            if time.monotonic() - self._last_flush > self.flush_every_s:
                self.flush()

    def flush(self) -> None:
        self._last_flush = time.monotonic()
        if not (self.enabled and self.run_id is not None and self._pending):
            self._pending.clear()
            return
        from mlflow.entities import Metric

        stamp = int(time.time() * 1000)
        metrics = [Metric(k, v, stamp, s) for k, v, s in self._pending]
        self._pending = []
        for start in range(0, len(metrics), 1000):
            chunk = metrics[start : start + 1000]
            self._call("log metrics", lambda chunk=chunk: self._get_client().log_batch(self.run_id, metrics=chunk))

    def finish(self, status: str = "FINISHED") -> None:
        self.flush()
        if self.enabled and self.run_id is not None:
            self._call("end run", lambda: self._get_client().set_terminated(self.run_id, status=status))


MLFLOW_DISABLE_ENV = "SOFTARM_NO_MLFLOW"
"""Set to 1 to turn MLflow logging of evaluations off (tests, quick runs)."""


def log_cell_summary(
    summary: Mapping[str, Any],
    cell: Mapping[str, Any],
    partition: str | Path,
    parent: str | None,
    params: Mapping[str, Any],
) -> str | None:
    """Log the summary row of one evaluated cell (:func:`softarm.lake.query.summarize`) to MLflow,
    nested under its training run.

    The run's key is the lake partition plus the noise seed and action mode, so logging the
    same evaluation again replaces its run.
    """
    metrics = {
        k: float(v)
        for k, v in summary.items()
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v is not None and k not in cell
    }
    label = " ".join(f"{k}={cell[k]}" for k in ("arch", "n", "seed", "scenario", "update"))
    key = (
        f"{Path(partition).resolve()}|eval_seed={params.get('eval_seed')}|deterministic={summary.get('deterministic')}"
    )
    return log_evaluation(
        run_name=f"eval {label}",
        params={**cell, **params},
        metrics=metrics,
        tags={"softarm.kind": "evaluation", "softarm.lake_partition": str(Path(partition).resolve())},
        parent=parent,
        key=key,
    )


EVAL_KEY_TAG = "softarm.eval_key"


def log_evaluation(
    run_name: str,
    params: Mapping[str, Any],
    metrics: Mapping[str, float],
    tags: Mapping[str, str],
    parent: str | None,
    key: str,
    tracker: Tracker | None = None,
) -> str | None:
    """Log one evaluation as a finished run nested under the training run ``parent``.

    ``key`` names the evaluation (lake partition and noise seed); an earlier run with the same
    key is deleted first, so re-logging an evaluation replaces it instead of doubling it.
    Returns the run id, or None when the store is unusable (one warning, never an error).
    """
    tracker = tracker or Tracker(fallback="the evaluation goes on, its results are in the lake")

    def drop_earlier() -> None:
        client = tracker._get_client()
        experiment = client.get_experiment_by_name(EXPERIMENT)
        if experiment is None:
            return
        quoted = key.replace("'", "\\'")
        for run in client.search_runs([experiment.experiment_id], f"tags.`{EVAL_KEY_TAG}` = '{quoted}'"):
            client.delete_run(run.info.run_id)

    tracker._call("replace evaluation run", drop_earlier)
    run_tags = {**tags, EVAL_KEY_TAG: key} | ({"mlflow.parentRunId": parent} if parent else {})
    tracker.start(run_name, params, run_tags)
    tracker.log_metrics(metrics, step=0)
    tracker.finish()
    run_id, tracker.run_id = tracker.run_id, None
    return run_id


TRAINING_KEY_TAG = "softarm.training_key"


def ensure_training_run(run_dir: str | Path, tracker: Tracker | None = None) -> str | None:
    """The MLflow run of the training in ``run_dir`` in ``tracker``'s store, completed from its files if needed.

    A training logs itself while it runs; if the store was down (or another one), the run is
    created here from its summary and metrics (:class:`softarm.rl.rundir.RunDir`), once (found
    again by its key tag); a run the training left unfinished gets the metrics it missed. None
    when the training has no summary or the store is unusable.
    """
    import polars as pl

    from softarm.rl.rundir import RunDir

    run = RunDir(Path(run_dir).resolve())
    summary = run.read_summary()
    if summary is None:
        return None
    try:
        tracking = run.read_tracking()
        metrics = run.read_metrics()
    except (OSError, ValueError):
        return None
    tracker = tracker or Tracker(fallback="its metrics stay in metrics.parquet and the lake")
    key = f"{run.root}|{summary.get('config_hash')}"

    def find() -> tuple[str | None, str | None, int]:
        """(run id, status, last logged update) of the training's run in this store."""
        client = tracker._get_client()
        run = None
        known = summary.get("mlflow_run_id") or tracking.get("run_id")
        if known:  # run ids are unique across stores: found here, it is this training's run
            with contextlib.suppress(Exception):  # not in this store, or deleted
                run = client.get_run(known)
        if run is None:
            experiment_id = ensure_experiment(client)
            found = client.search_runs([experiment_id], f"tags.`{TRAINING_KEY_TAG}` = '{key.replace(chr(39), '')}'")
            run = found[0] if found else None
        if run is None:
            return None, None, 0
        logged = client.get_metric_history(run.info.run_id, "entropy")
        return run.info.run_id, run.info.status, max((m.step for m in logged), default=0)

    found = tracker._call("find training run", find)
    if found is None:
        return None
    run_id, status, last = found
    if status == "FINISHED":
        return run_id
    tags = {
        "git_commit": str(summary.get("git_commit") or "unknown"),
        "config_hash": str(summary.get("config_hash")),
        "arch": str(summary["arch"]),
        "n": str(summary["n"]),
        "seed": str(summary["seed"]),
        "budget": str(summary.get("budget")),
        TRAINING_KEY_TAG: key.replace("'", ""),
        "softarm.logged_from": "metrics.parquet",
    }
    params = {k: summary.get(k) for k in ("arch", "n", "seed", "budget", "updates", "env_steps")}
    run_id = tracker.start(f"{summary['arch']}-n{summary['n']}-s{summary['seed']}", params, tags, run_id=run_id)
    for row in metrics.filter(pl.col("update") > last).iter_rows(named=True):
        tracker.log_metrics({k: v for k, v in row.items() if k != "update" and v is not None}, step=row["update"])
    tracker.finish()
    return run_id if tracker.enabled else None
