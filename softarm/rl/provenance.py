"""What could confound a training, recorded as data beside its results.

Two sets of trainings compared for one factor (an arch, a reward, an observation) differ in that
factor only if everything else that shapes a trained policy is equal: the precision the updates
ran in, the CPU's kernels, torch, the code that simulates and trains, the configuration. A
training writes :func:`training_provenance` into ``train_summary.json`` and its MLflow params;
``softarm lake ingest-training`` puts it in the lake's ``provenance`` table, and
:mod:`softarm.report.confounds` lists what differs between two sets.
"""

from __future__ import annotations

import functools
import hashlib
import platform
from pathlib import Path
from typing import TYPE_CHECKING, Any

from softarm.config import PROVENANCE_KEYS

if TYPE_CHECKING:
    from softarm.rl.train import Learner

PACKAGE = Path(__file__).resolve().parents[1]
CODE_PARTS = ("budgets.py", "config", "envs", "evaluation", "rl", "sim.py")
"""The parts of the package whose code decides what a training learns and how it is scored (the
simulator, the environment and task, the learners, the evaluation); the reports, the lake and
the commands are left out, so a change there leaves the hash as it was."""

COMPARED_FACTORS = (*PROVENANCE_KEYS, "evaluation")
"""What a comparison may name as its factor: a recorded key, or the evaluation mode."""

UNKNOWN = "unknown"
"""The value of a key that nothing recorded (a training made before it was recorded)."""


@functools.cache
def code_hash() -> str:
    """The first 16 hex digits of the SHA-256 over :data:`CODE_PARTS`' Python files (path and bytes)."""
    digest = hashlib.sha256()
    for part in CODE_PARTS:
        root = PACKAGE / part
        for path in sorted([root] if root.is_file() else root.rglob("*.py")):
            digest.update(path.relative_to(PACKAGE).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


@functools.cache
def cpu_model() -> str | None:
    """This machine's CPU model (``model name`` in /proc/cpuinfo), or None where it has none."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def training_provenance(learner: Learner, commit: str | None) -> dict[str, str]:
    """:data:`PROVENANCE_KEYS` of ``learner``'s training, run here by the code at ``commit``. Its
    ``reward`` is the one its heads learn from: ``team`` (r) or ``shaped`` (the r_i)."""
    import torch

    from softarm.rl.rollout import trains_on_team_reward

    spec, hparams = learner.spec, learner.spec.hparams
    observation = spec.env.observation
    return {
        "precision": learner.precision.effective,
        "cpu_model": cpu_model() or platform.processor() or UNKNOWN,
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "torch_version": torch.__version__,
        "code_hash": code_hash(),
        "config_hash": spec.config_hash(),
        "commit": commit or UNKNOWN,
        "budget": spec.budget_name,
        "observation": observation.kind + ("" if observation.neighbours is None else f" k={observation.neighbours}"),
        "messages": hparams.messages + (f" x{hparams.message_rounds}" if hparams.message_rounds != 1 else ""),
        "reward": "team" if trains_on_team_reward(learner.agent, hparams.reward) else "shaped",
    }


def from_summary(
    summary: dict[str, Any], manifest: dict[str, Any] | None = None, config: dict[str, Any] | None = None
) -> dict[str, str]:
    """:data:`PROVENANCE_KEYS` of a training from its ``train_summary.json``: what it recorded, else,
    where the training's configuration hash is its published folder's, what the folder's
    ``manifest.json`` says (CPU, commit) and its ``config/train.yaml`` (``config``) set (an
    explicit precision, the observation, the messages), else :data:`UNKNOWN`."""
    recorded = dict(summary.get("provenance") or {})
    # A folder's manifest and config describe the trainings of its own configuration, not those
    # merged into it from elsewhere (``publish --add``).
    own = bool(summary.get("config_hash")) and summary.get("config_hash") == (manifest or {}).get("config_hash")
    manifest = manifest if own else {}
    fallback = {
        # Before the reward was a setting every learner had the paper's: r for PPO, the r_i otherwise.
        "reward": None if "provenance" in summary else ("team" if summary.get("arch") == "ppo" else "shaped"),
        "precision": summary.get("precision_effective"),
        "cpu_model": manifest.get("cpu_model"),
        "cpu_capability": manifest.get("cpu_capability"),
        "config_hash": summary.get("config_hash"),
        "commit": summary.get("git_commit") or manifest.get("commit"),
        "budget": summary.get("budget"),
    }
    if config and own:
        fallback |= _from_config(config) | {k: v for k, v in fallback.items() if v is not None}
    return {key: str(recorded.get(key) or fallback.get(key) or UNKNOWN) for key in PROVENANCE_KEYS}


def _from_config(config: dict[str, Any]) -> dict[str, str | None]:
    """The keys a workflow's ``config/train.yaml`` decides: an explicit precision (``auto`` depends
    on the CPU), the observation and the message topology, with their defaults."""
    train = config.get("train") or {}
    observation = (config.get("env") or {}).get("observation") or {}
    kind, neighbours = observation.get("kind", "full"), observation.get("neighbours")
    messages, rounds = train.get("messages", "mean_field"), train.get("message_rounds", 1)
    precision = train.get("precision", "fp32")
    return {
        "precision": precision if precision in ("fp32", "bf16") else None,
        "observation": str(kind) + ("" if neighbours is None else f" k={neighbours}"),
        "messages": str(messages) + (f" x{rounds}" if rounds != 1 else ""),
    }
