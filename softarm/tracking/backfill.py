"""Logging a training the store missed (down, or another store) from the files it left:
``softarm lake log-mlflow`` calls :func:`ensure_training_run` before nesting evaluations under it."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any, Protocol

from softarm.tracking.client import Tracker, ensure_experiment
from softarm.tracking.runs import TRAINING_KEY_TAG, training_run


class TrainingFiles(Protocol):
    """What the backfill reads of a training's folder; :class:`softarm.rl.rundir.RunDir` is one
    (handed in by the caller: the tracking package knows no learner code)."""

    root: Path

    def read_summary(self) -> dict[str, Any] | None: ...

    def read_tracking(self) -> dict[str, Any]: ...

    def read_metrics(self) -> Any: ...


def ensure_training_run(run: TrainingFiles, tracker: Tracker | None = None) -> str | None:
    """The MLflow run of the training in the folder ``run`` in ``tracker``'s store, completed from its files if needed.

    A training logs itself while it runs; if the store was down (or another one), the run is
    created here from its summary and metrics, once (found again by its key tag); a run the
    training left unfinished gets the metrics it missed. None when the training has no summary
    or the store is unusable.
    """
    import polars as pl

    summary = run.read_summary()
    if summary is None:
        return None
    try:
        tracking = run.read_tracking()
        metrics = run.read_metrics()
    except (OSError, ValueError):
        return None
    tracker = tracker or Tracker(fallback="its metrics stay in metrics.parquet and the lake")
    key = f"{Path(run.root).resolve()}|{summary.get('config_hash')}"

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
    name, tags = training_run(
        summary["arch"],
        summary["n"],
        summary["seed"],
        summary.get("budget"),
        summary.get("config_hash"),
        summary.get("git_commit"),
    )
    tags |= {TRAINING_KEY_TAG: key.replace("'", ""), "softarm.logged_from": "metrics.parquet"}
    params = {k: summary.get(k) for k in ("arch", "n", "seed", "budget", "updates", "env_steps")}
    run_id = tracker.start(name, params, tags, run_id=run_id)
    for row in metrics.filter(pl.col("update") > last).iter_rows(named=True):
        tracker.log_metrics({k: v for k, v in row.items() if k != "update" and v is not None}, step=row["update"])
    tracker.finish()
    return run_id if tracker.enabled else None
