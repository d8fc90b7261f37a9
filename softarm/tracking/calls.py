"""Bounded store calls: each runs in a helper thread, waited for a bounded time, with SIGTERM and
SIGINT held meanwhile (a kill never cuts a store transaction short, and a pending one ends the
wait within ``STOP_GRACE_S``), and what MLflow and its libraries log from that thread dropped."""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

T = TypeVar("T")

STORE_THREAD = "softarm-mlflow"
"""The name of the threads store calls run in (:func:`bounded`)."""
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
    the block end early once one has come (:func:`stop_pending`).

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
"""The ``stopping`` of each caller whose store call is in progress (:func:`store_call`)."""


@contextlib.contextmanager
def store_call(stopping: Callable[[], bool]) -> Iterator[None]:
    """The block of one store call: SIGTERM/SIGINT are held (:func:`_signals_deferred`), and its
    waits end early once one has come or ``stopping()`` says the caller was told to stop before."""
    _stop_checks.append(stopping)
    try:
        with _signals_deferred():
            yield
    finally:
        _stop_checks.remove(stopping)


def stop_pending() -> bool:
    """Whether SIGTERM or SIGINT came while a store call holds them, or the caller of the store
    call in progress was told to stop before (its ``stopping``)."""
    return any(_held) or any(check() for check in _stop_checks)


def pause(seconds: float) -> None:
    """Sleep ``seconds``, or until a stop signal is pending."""
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0 and not stop_pending():
        time.sleep(min(0.05, left))


class NoAnswer(Exception):
    """A store call given up: its time bound passed, or a stop signal came first."""


def bounded(fn: Callable[[], T], seconds: float) -> T:
    """``fn()`` in a daemon thread, waited for at most ``seconds`` (then :class:`NoAnswer`), and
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
            if not stopping and stop_pending():
                stopping, deadline = True, min(deadline, now + STOP_GRACE_S)
            if now >= deadline:
                break
            worker.join(min(0.05, deadline - now))
    if worker.is_alive():
        raise NoAnswer("a stop signal came first" if stopping else f"no answer within {seconds:.0f} s")
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


class _QuietStoreThreads(logging.Filter):
    """Drops the records logged from a store thread: the Tracker's one warning reports the failure."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.threadName.startswith(STORE_THREAD)


_QUIET = _QuietStoreThreads()
_NOISY = ("mlflow", "sqlalchemy", "alembic", "huey", "urllib3", "requests")


def quiet_store_threads() -> None:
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
