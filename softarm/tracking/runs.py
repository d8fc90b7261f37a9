"""The runs softarm logs: a training's run (its name and tags, :func:`training_run`) and the
evaluations nested under it (:func:`log_cell_summary`, :func:`log_evaluation`)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from softarm.tracking.client import EXPERIMENT, Tracker

MLFLOW_DISABLE_ENV = "SOFTARM_NO_MLFLOW"
"""Set to 1 to turn MLflow logging of evaluations off (tests, quick runs)."""
EVAL_KEY_TAG = "softarm.eval_key"
TRAINING_KEY_TAG = "softarm.training_key"


def training_run(
    arch: str, n: int, seed: int, budget: str | None, config_hash: str | None, git_commit: str | None
) -> tuple[str, dict[str, str]]:
    """The name and tags of the MLflow run of the training (``arch``, ``n``, ``seed``), the same
    whether the training logs itself or is logged later from its files."""
    tags = {
        "git_commit": str(git_commit or "unknown"),
        "config_hash": str(config_hash),
        "arch": str(arch),
        "n": str(n),
        "seed": str(seed),
        "budget": str(budget),
    }
    return f"{arch}-n{n}-s{seed}", tags


def log_cell_summary(
    summary: Mapping[str, Any],
    cell: Mapping[str, Any],
    partition: str | Path,
    parent: str | None,
    params: Mapping[str, Any],
) -> str | None:
    """Log the summary row of one evaluated cell (:func:`softarm.lake.summary.summarize`) to MLflow,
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
