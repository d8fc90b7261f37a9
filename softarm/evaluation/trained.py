"""Trained controllers: the actor of a checkpoint as a :class:`~softarm.evaluation.policies.Controller`.

The learners' actors are Tanh-Gaussians: force = f_max * tanh(u), u ~ N(mu(s), sigma)
(:func:`softarm.rl.distribution.squash`). Here z comes from the episode's noise stream and
u = mu + sigma * z, the distribution the learner sampled from, row by row; a deterministic
controller takes u = mu.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from softarm.config import EnvConfig, from_mapping
from softarm.envs.observations import state_dim
from softarm.rl.checkpoint import CheckpointError, load_checkpoint
from softarm.rl.distribution import policy_log_std, squash
from softarm.rl.hparams import Hyperparams
from softarm.rl.networks import build_agent
from softarm.rl.rollout import RunningNorm
from softarm.streams import NoiseKind


class TrainedPolicy:
    """The actor of a checkpoint payload, acting on raw states like the baselines.

    Attributes ``arch``, ``n_sections``, ``update``, ``seed`` and ``hparams`` let a caller check
    the checkpoint is the one it expects; ``env_config`` is the env it acts in (the checkpoint's
    unless ``env_config`` is given), while ``f_max`` stays the checkpoint's, the force scale the
    actor was trained with. MAPPO: each agent's action depends only on o_i and the messages c_i;
    no critic is built or loaded.

    A matrix product's result for one row can depend (by ~1e-7) on how many rows it is
    computed with, which would make an episode depend on the batch size. So the actor runs on
    one thread (set for the process here), on chunks of exactly ``CHUNK`` rows (zero-padded);
    each row's mean is then bit-identical for any batch (tests/evaluation/test_runner.py checks it).
    """

    CHUNK = 64

    def __init__(
        self, payload: dict[str, Any], deterministic: bool = False, env_config: EnvConfig | None = None
    ) -> None:
        torch.set_num_threads(1)
        config = payload["config"]
        self.arch: str = payload["arch"]
        self.n_sections: int = int(payload["n_sections"])
        self.update: int = int(payload["update"])
        self.seed: int = int(payload["seed"])
        self.noise: NoiseKind | None = None if deterministic else "normal"
        self.hparams = from_mapping(Hyperparams, config["train"], prefix="train")
        trained_in: EnvConfig = from_mapping(EnvConfig, config["env"], prefix="env")
        self.env_config = env_config or trained_in
        self.f_max = trained_in.task.f_max
        # The actor observes as it was trained: the checkpoint's env.observation, not env_config's.
        self.agent = build_agent(
            self.arch, self.n_sections, self.hparams, critic=False, observation=trained_in.observation
        )
        actor_state = {k: v for k, v in payload["model"].items() if not k.startswith("critic.")}
        self.agent.load_state_dict(actor_state)
        self.agent.eval()
        self.norm = RunningNorm(state_dim(self.n_sections), self.hparams.normalize_obs)
        self.norm.load_state_dict(payload["normalizer"])

    def mean(self, state: np.ndarray) -> np.ndarray:
        """Pre-tanh mean u [B, 3n] (float64) of raw states [B, 6n+3]."""
        batch = state.shape[0]
        padded = np.zeros((batch + (-batch) % self.CHUNK, state.shape[1]))
        padded[:batch] = state
        with torch.no_grad():
            chunks = [
                self.agent.mean(self.norm(chunk)).reshape(self.CHUNK, -1)
                for chunk in np.split(padded, padded.shape[0] // self.CHUNK)
            ]
        return torch.cat(chunks).double().numpy()[:batch]

    def act(self, state: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """Forces [B, 3n] in N for raw states [B, 6n+3] and standard normals [B, 3n] (None: the mean action)."""
        state = np.asarray(state, dtype=np.float64)
        width = state_dim(self.n_sections)
        if state.ndim != 2 or state.shape[1] != width:
            raise ValueError(f"state must have shape [B, {width}], got {state.shape}")
        u = self.mean(state)
        if noise is not None:
            std = np.exp(policy_log_std(self.agent).detach().double().numpy()).reshape(-1)
            u = u + std * noise
        return squash(u, self.f_max)


def check_policy_fields(payload: dict[str, Any]) -> None:
    """ValueError naming the field unless ``payload`` has what :class:`TrainedPolicy` reads, of the
    right kind: a file that passed the checkpoint checks may still be crafted (``seed: -5``)."""
    from softarm.config import ARCHS, MAX_SECTIONS, SEED_MAX

    for key, kind in (("config", dict), ("model", dict), ("normalizer", dict)):
        if not isinstance(payload.get(key), kind):
            raise ValueError(f"no {key} mapping" if key not in payload else f"{key} is not a mapping")
    for key in ("train", "env"):
        if not isinstance(payload["config"].get(key), dict):
            raise ValueError(f"config.{key} is not a mapping")
    if payload.get("arch") not in ARCHS:
        raise ValueError(f"arch must be one of {', '.join(ARCHS)}, got {payload.get('arch')!r}")
    for key, low, high in (("n_sections", 1, MAX_SECTIONS), ("seed", 0, SEED_MAX), ("update", 0, 2**63 - 1)):
        value = payload.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ValueError(f"{key} must be an integer in {low}..{high}, got {value!r}")


def _unloadable(err: Exception) -> str:
    """The first line of why a crafted payload did not build into a policy, without PyTorch's advice."""
    if isinstance(err, KeyError):
        return f"no {err.args[0]!r}" if err.args else "a key is missing"
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    reasons = [line for line in lines if not line.startswith("Error(s) in loading state_dict")]
    first = (reasons or lines or [type(err).__name__])[0].split(": copying a param")[0]
    return first if len(first) <= 200 else first[:200] + " ..."


def load_policy(
    path: str | Path,
    deterministic: bool = False,
    arch: str | None = None,
    n_sections: int | None = None,
    env_config: EnvConfig | None = None,
) -> TrainedPolicy:
    """The policy (actor only) of the checkpoint at ``path``; ValueError if it is not of ``arch`` / ``n_sections``,
    a :class:`~softarm.rl.checkpoint.CheckpointError` naming the file and the field if its fields do not make a
    policy (missing, of the wrong kind or size: a crafted file)."""
    if Path(path).is_dir():
        raise ValueError(f"checkpoint {path} is a directory, not a checkpoint file")
    payload = load_checkpoint(Path(path))
    try:
        check_policy_fields(payload)
        policy = TrainedPolicy(payload, deterministic=deterministic, env_config=env_config)
    except (KeyError, TypeError, ValueError, RuntimeError, IndexError) as err:
        raise CheckpointError(f"checkpoint {path} does not hold a softarm policy: {_unloadable(err)}") from None
    if arch is not None and policy.arch != arch:
        raise ValueError(f"checkpoint {path} is arch {policy.arch!r}, expected {arch!r}")
    if n_sections is not None and policy.n_sections != n_sections:
        raise ValueError(f"checkpoint {path} has n={policy.n_sections}, expected n={n_sections}")
    return policy
