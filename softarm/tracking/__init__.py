"""MLflow tracking that never stops a training run or an evaluation.

One MLflow run per training (experiment ``softarm``), and one per evaluation nested under its
training run (:func:`log_cell_summary`, :func:`log_evaluation`). The store defaults to
``sqlite:///<cwd>/mlflow.db`` (so ``softarm workflow ui`` in the workflow root shows the runs);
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

Modules, each importing only those above it in this list:

- :mod:`~softarm.tracking.calls`: bounded store calls (helper thread, time bound, SIGTERM/SIGINT
  deferred, the store threads' logs dropped);
- :mod:`~softarm.tracking.opening`: opening a store (a new SQLite file built under a lock);
- :mod:`~softarm.tracking.client`: :class:`Tracker` and the experiment;
- :mod:`~softarm.tracking.runs`: a training's run name and tags, the evaluations' runs;
- :mod:`~softarm.tracking.backfill`: a training the store missed, logged from its files;
- :mod:`~softarm.tracking.ui`: the MLflow UI opened on the runs (``softarm workflow ui``).

Layering: softarm's packages import downwards only, ``softarm.config`` and ``softarm.atomic`` at
the bottom; this package sits just above them (it imports ``softarm.atomic`` alone) and below the
learners (:mod:`softarm.rl`), the evaluation and the commands, which import it. It knows a
training's folder only through what its caller hands it (:class:`~softarm.tracking.backfill.TrainingFiles`).
"""

from softarm.tracking.backfill import ensure_training_run
from softarm.tracking.calls import STOP_GRACE_S
from softarm.tracking.client import (
    EXPERIMENT,
    EXPERIMENT_TAGS,
    Tracker,
    default_tracking_uri,
    ensure_experiment,
    flatten,
)
from softarm.tracking.runs import MLFLOW_DISABLE_ENV, log_cell_summary, log_evaluation, training_run

__all__ = [
    "EXPERIMENT",
    "EXPERIMENT_TAGS",
    "MLFLOW_DISABLE_ENV",
    "STOP_GRACE_S",
    "Tracker",
    "default_tracking_uri",
    "ensure_experiment",
    "ensure_training_run",
    "flatten",
    "log_cell_summary",
    "log_evaluation",
    "training_run",
]
