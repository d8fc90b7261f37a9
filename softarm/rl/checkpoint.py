"""Checkpoints: atomic writes, safe loads (``weights_only=True``), and the evaluator's policy loader.

A checkpoint is a dict of tensors and primitive containers only (see
:meth:`softarm.rl.train.Learner.payload`), so loading one never runs code.

Where a run keeps its checkpoints is :class:`softarm.rl.rundir.RunDir`'s business.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from softarm.atomic import atomic_write
from softarm.config import EnvConfig, from_mapping
from softarm.rl.hparams import Hyperparams
from softarm.rl.networks import build_agent
from softarm.rl.rollout import RunningNorm

FORMAT = "softarm-rl-checkpoint/1"


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read (corrupted, truncated, or not a softarm checkpoint)."""


def link_checkpoint(src: Path, dst: Path) -> None:
    """Give ``src`` the second name ``dst`` atomically: a hard link (no second copy), else a copy."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.parent / f".{dst.name}.link.tmp"
    tmp.unlink(missing_ok=True)
    try:
        os.link(src, tmp)
    except OSError:  # a file system without hard links
        data = Path(src).read_bytes()
        atomic_write(dst, lambda f: f.write(data))
        return
    os.replace(tmp, dst)


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` to ``path`` atomically: temp file in the same folder, fsync, rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: torch.save(canonical({"format": FORMAT, **payload}), f))


def canonical(obj: Any) -> Any:
    """``obj`` with every string interned, so pickle's memo (hence the bytes) depends only on the values.

    Without this a resumed run, whose optimiser keys come from an unpickled checkpoint, would
    write the same values with different back-references than an uninterrupted run.
    """
    if isinstance(obj, str):
        return sys.intern(obj)
    if isinstance(obj, dict):
        return {canonical(k): canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(canonical(v) for v in obj)
    return obj


def load_checkpoint(path: Path) -> dict[str, Any]:
    """The payload in ``path``; :class:`CheckpointError` (one line, naming the file) if unreadable."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - any unpickling failure: a damaged or unsafe file
        raise CheckpointError(f"checkpoint {path} is corrupted, truncated or holds more than tensors "
                              f"({load_failure(err)})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} is not a softarm checkpoint ({FORMAT})")
    return payload


def load_failure(err: Exception) -> str:
    """PyTorch's reason for refusing a file, without its advice to retry with ``weights_only=False``
    (which would run the code a malicious file carries) or to allow-list globals."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    reasons = [line for line in lines if "weights_only" not in line
               and not line.startswith(("Please", "Check the documentation", "Weights only load failed"))]
    if not reasons:
        return type(err).__name__
    first = reasons[0].split(". ")[0].rstrip(".")
    return first if len(first) <= 240 else first[:240] + "..."


class TrainedPolicy:
    """The actor of a checkpoint, acting on raw states like the baselines in :mod:`softarm.policies`.

    Attributes ``arch``, ``n_sections``, ``update``, ``seed``, ``env_config`` and ``hparams`` let a
    caller check the checkpoint is the one it expects. MAPPO: each agent's action depends only on
    o_i and the messages c_i; no critic is built or loaded.
    """

    def __init__(self, payload: dict[str, Any], deterministic: bool = False) -> None:
        config = payload["config"]
        self.arch: str = payload["arch"]
        self.n_sections: int = int(payload["n_sections"])
        self.update: int = int(payload["update"])
        self.seed: int = int(payload["seed"])
        self.deterministic = deterministic
        self.hparams = from_mapping(Hyperparams, config["train"], prefix="train")
        self.env_config: EnvConfig = from_mapping(EnvConfig, config["env"], prefix="env")
        self.f_max = self.env_config.task.f_max
        self.agent = build_agent(self.arch, self.n_sections, self.hparams, critic=False)
        actor_state = {k: v for k, v in payload["model"].items() if not k.startswith("critic.")}
        self.agent.load_state_dict(actor_state)
        self.agent.eval()
        self.norm = RunningNorm(6 * self.n_sections + 3, self.hparams.normalize_obs)
        self.norm.load_state_dict(payload["normalizer"])

    def act(self, state: np.ndarray, rng: torch.Generator | None = None) -> np.ndarray:
        """Forces [B, 3n] in N for raw states [B, 6n+3]; sampled (from ``rng``) unless deterministic."""
        state = np.asarray(state, dtype=np.float64)
        if state.ndim != 2 or state.shape[1] != 6 * self.n_sections + 3:
            raise ValueError(f"state must have shape [B, {6 * self.n_sections + 3}], got {state.shape}")
        with torch.no_grad():
            u = self.agent.mean(self.norm(state))
            if not self.deterministic:
                u = u + torch.exp(self.agent.log_std) * torch.randn(u.shape, generator=rng)
            return (self.f_max * torch.tanh(u)).reshape(state.shape[0], -1).double().numpy()


def load_policy(
    path: str | Path, deterministic: bool = False, arch: str | None = None, n_sections: int | None = None
) -> TrainedPolicy:
    """The policy (actor only) of the checkpoint at ``path``; ValueError if it is not of ``arch`` / ``n_sections``."""
    policy = TrainedPolicy(load_checkpoint(Path(path)), deterministic=deterministic)
    if arch is not None and policy.arch != arch:
        raise ValueError(f"checkpoint {path} is a {policy.arch} policy, expected {arch}")
    if n_sections is not None and policy.n_sections != n_sections:
        raise ValueError(f"checkpoint {path} has n={policy.n_sections}, expected n={n_sections}")
    return policy
