"""Resuming a training from its folder: the newest checkpoint of the same configuration (one of
another is set aside) and the metric rows of the updates it holds (:func:`resume`)."""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING, Any

from softarm.config import EnvConfig, to_dict
from softarm.lake.schema import TRAINING, TRAINING_TIMING_COLUMNS
from softarm.rl.hparams import Hyperparams
from softarm.rl.rundir import RunDir
from softarm.tracking import flatten

if TYPE_CHECKING:
    from softarm.rl.train import Learner

DETERMINISTIC_COLUMNS = tuple(
    c for c in TRAINING.schema.names if c not in ("update", "env_steps", *TRAINING_TIMING_COLUMNS)
)
"""The learner's statistics of an update (kept in the checkpoint: a resumed run has them bit for bit)."""


def _with_defaults(found: dict[str, Any], defaults: dict[str, Any]) -> dict[str, Any]:
    """``found`` with every key of ``defaults`` it lacks filled in, nested mappings alike."""
    filled = {**{k: v for k, v in defaults.items() if k not in found}, **found}
    for key, default in defaults.items():
        if isinstance(default, dict) and isinstance(found.get(key), dict):
            filled[key] = _with_defaults(found[key], default)
    return filled


def same_configuration(found: dict[str, Any], wanted: dict[str, Any]) -> bool:
    """Whether a checkpoint's resolved configuration ``found`` is that of ``wanted``.

    A hyperparameter or env setting that the checkpoint's code did not have yet counts as its
    default: fields are added to :class:`Hyperparams` and :class:`EnvConfig` with defaults that
    keep the earlier behaviour bit for bit, so a run checkpointed before the field existed
    resumes instead of starting over.
    """
    defaults = {"train": to_dict(Hyperparams()), "env": to_dict(EnvConfig())}
    return _with_defaults(found, defaults) == wanted


def set_aside_stale_run(run: RunDir, found: dict[str, Any], wanted: dict[str, Any]) -> None:
    """Move the files of a run with another configuration to ``stale/``, so the new configuration
    starts fresh and nothing is silently mixed."""
    old, new = flatten(found), flatten(wanted)
    changed = sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
    stale = run.set_aside()
    shown = ", ".join(changed[:5]) + (f" and {len(changed) - 5} more" if len(changed) > 5 else "")
    print(
        f"softarm train: {run} held checkpoints of another configuration (differs in {shown}); "
        f"moved them to {stale}, starting from update 0",
        file=sys.stderr,
    )


def restored_rows(run: RunDir, learner: Learner) -> list[dict[str, float]]:
    """The metric rows of the updates a resumed ``learner`` has done: its history, and the timings
    of the earlier attempt where its progress file still has them (NaN where not)."""
    timings = run.read_progress_timings()
    steps_per_update = learner.spec.budget.steps_per_arm * learner.spec.budget.num_arms
    rows = []
    for i in range(learner.update):
        timing = timings.get(i + 1, {})
        rows.append(
            {"update": i + 1, "env_steps": (i + 1) * steps_per_update}
            | {k: learner.history[k][i] for k in DETERMINISTIC_COLUMNS}
            | {k: timing.get(k, math.nan) for k in TRAINING_TIMING_COLUMNS}
        )
    return rows


def resume(run: RunDir, learner: Learner) -> list[dict[str, float]]:
    """Load into a new ``learner`` the newest valid checkpoint in ``run`` of its configuration
    (none: it starts at update 0), ready the folder for its checkpoints, and return the metric
    rows of the updates it has done."""
    wanted = learner.spec.resolved()
    payload = run.newest_valid_checkpoint()
    if payload is not None and not same_configuration(payload["config"], wanted):
        set_aside_stale_run(run, payload["config"], wanted)
        payload = None
    if payload is not None:
        learner.load(payload)
        print(f"softarm train: resuming {run} from update {learner.update}", file=sys.stderr)
    run.checkpoint_dir.mkdir(parents=True, exist_ok=True)
    run.remove_stale_temp_files()
    return restored_rows(run, learner)
