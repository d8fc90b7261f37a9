"""What a training records of itself besides its checkpoints: the commit it ran (:func:`git_commit`),
its MLflow run (:func:`open_tracking`) and its summary, ``train_summary.json`` (:func:`write_summary`)."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from softarm.rl.provenance import training_provenance
from softarm.rl.rundir import RunDir
from softarm.tracking import Tracker, training_run

if TYPE_CHECKING:
    from softarm.rl.train import Learner


def git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            cwd=Path(__file__).resolve().parent,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def open_tracking(run: RunDir, learner: Learner, tracker: Tracker, commit: str | None) -> str | None:
    """Start the run's MLflow run, or reopen the one ``tracking.json`` names if it is in the same store;
    its params are the resolved spec, the precision the updates run in and the training's provenance."""
    spec = learner.spec
    previous = run.read_tracking()
    previous_run = previous.get("run_id") if previous.get("tracking_uri") == tracker.uri else None
    name, tags = training_run(spec.arch, spec.n, spec.seed, spec.budget_name, spec.config_hash(), commit)
    run_id = tracker.start(
        run_name=name,
        params=spec.resolved()
        | {"precision_effective": learner.precision.effective, "provenance": training_provenance(learner, commit)},
        tags=tags,
        run_id=previous_run,
    )
    run.write_tracking(run_id, tracker.uri)
    return run_id


def write_summary(
    run: RunDir, learner: Learner, rows: list[dict[str, float]], run_id: str | None, commit: str | None
) -> dict[str, Any]:
    """Write ``train_summary.json``: what the run is and did (updates, steps, mean speeds, MLflow run); returns it."""
    spec = learner.spec
    summary = {
        "arch": spec.arch,
        "n": spec.n,
        "seed": spec.seed,
        "budget": spec.budget_name,
        "precision": spec.hparams.precision,
        "precision_effective": learner.precision.effective,
        "precision_reason": learner.precision.reason,
        "updates": learner.update,
        "env_steps": learner.env_steps,
        "wall_time_s": rows[-1]["wall_time_s"] if rows else 0.0,
        "env_steps_per_s": float(np.nanmean([r["env_steps_per_s"] for r in rows])) if rows else math.nan,
        "samples_per_s": float(np.nanmean([r["samples_per_s"] for r in rows])) if rows else math.nan,
        "mlflow_run_id": run_id,
        "git_commit": commit,
        "config_hash": spec.config_hash(),
        # What could confound a comparison with other trainings: of the process that finished it.
        "provenance": training_provenance(learner, commit),
    }
    run.write_summary(summary)
    return summary
