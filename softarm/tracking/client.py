"""The MLflow client softarm logs through: :class:`Tracker`, a best-effort run whose store calls
are bounded (:mod:`softarm.tracking.calls`) and whose store is opened safely
(:mod:`softarm.tracking.opening`); a store that stays unusable is one warning, then tracking is off."""

from __future__ import annotations

import math
import os
import random
import re
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from softarm.tracking.calls import NoAnswer, bounded, pause, quiet_store_threads, stop_pending, store_call
from softarm.tracking.opening import opening, slow_to_open

EXPERIMENT = "softarm"
# What an MLflow UI without the GenAI / Model training switch opens the experiment on (the runs,
# not the GenAI overview); where the switch is (3.18), it decides instead (softarm.tracking.ui).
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

        quiet_store_threads()
        with store_call(self.stopping):
            return self._call_held(what, fn)

    def _call_held(self, what: str, fn: Callable[[], T]) -> T | None:
        if self._client is not None:
            return self._retried(what, fn, self.timeout_s)
        try:
            with opening(self.uri, self.open_timeout_s):
                bound = self.open_timeout_s if slow_to_open(self.uri) else self.timeout_s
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
                    self._client = bounded(lambda: MlflowClient(tracking_uri=self.uri), deadline - time.monotonic())
                return bounded(fn, deadline - time.monotonic())
            except Exception as err:
                # An unknown URI scheme never gets better; nothing else is worth retrying past the bound.
                permanent = (
                    self._client is None
                    and isinstance(err, MlflowException)
                    and err.error_code == "INVALID_PARAMETER_VALUE"
                )
                backoff = self.backoff_s * 2**attempt * (1 + self._jitter.random())
                if (
                    permanent
                    or isinstance(err, NoAnswer)
                    or attempt == self.attempts - 1
                    or time.monotonic() + backoff >= deadline
                    or stop_pending()
                ):
                    return self._give_up(what, err)
                pause(backoff)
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
