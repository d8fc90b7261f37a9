"""Checkpoints: atomic writes and safe loads (``weights_only=True``).

A checkpoint is a dict of tensors and primitive containers only (see
:meth:`softarm.rl.train.Learner.payload`), so loading one never runs code.

Every file holds, beside its payload, the ``checksum`` of the payload's contents (SHA-256 over
every key, value, tensor dtype, shape and byte: :func:`content_checksum`), checked on load, so a
flipped byte in a tensor's data, which PyTorch reads without complaint, is a
:class:`CheckpointError` like a truncated file, and :meth:`softarm.rl.rundir.RunDir.newest_valid_checkpoint`
falls back to the previous file. Files written before the checksum existed hold none and load
as they always did; a file whose checksum is present and wrong never loads.

Where a run keeps its checkpoints is :class:`softarm.rl.rundir.RunDir`'s business.
A checkpoint's actor as a controller: :func:`softarm.evaluation.trained.load_policy`.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path
from typing import Any

import torch

from softarm.atomic import atomic_write, check_stays_inside

FORMAT = "softarm-rl-checkpoint/1"
CHECKSUM = "checksum"
"""The key of the payload's :func:`content_checksum` in the file (absent from what a load returns)."""


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read (corrupted, truncated, or not a softarm checkpoint)."""


def link_checkpoint(src: Path, dst: Path) -> None:
    """Give ``src`` the second name ``dst`` atomically: a hard link (no second copy), else a copy."""
    check_stays_inside(dst.parent, dst)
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
    """Write ``payload`` and its checksum to ``path`` atomically: temp file in the same folder,
    fsync, rename."""
    content = canonical({"format": FORMAT, **payload})
    atomic_write(Path(path), lambda f: torch.save({**content, CHECKSUM: content_checksum(content)}, f))


def content_checksum(payload: Any) -> str:
    """``sha256:<hex>`` of every key and value of ``payload`` in order: each tensor's dtype, shape
    and bytes, each other value's type and ``repr``; the same for the same contents, however
    pickle laid them out."""
    digest = hashlib.sha256()
    _digest(digest, payload)
    return f"sha256:{digest.hexdigest()}"


def _digest(digest: Any, obj: Any) -> None:
    if isinstance(obj, torch.Tensor):
        tensor = obj.detach().cpu().contiguous()
        digest.update(f"tensor {tensor.dtype} {tuple(tensor.shape)}:".encode())
        digest.update(tensor.reshape(-1).view(torch.uint8).numpy())
    elif isinstance(obj, dict):
        digest.update(f"dict {len(obj)}:".encode())
        for key, value in obj.items():
            _digest(digest, key)
            _digest(digest, value)
    elif isinstance(obj, (list, tuple)):
        digest.update(f"{type(obj).__name__} {len(obj)}:".encode())
        for value in obj:
            _digest(digest, value)
    else:
        digest.update(f"{type(obj).__name__} {obj!r};".encode())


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
    except Exception as err:
        raise CheckpointError(
            f"checkpoint {path} is corrupted, truncated or holds more than tensors ({load_failure(err)})"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} is not a softarm checkpoint ({FORMAT})")
    checksum = payload.pop(CHECKSUM, None)  # None: written before checksums, loads as it always did
    if checksum is not None and checksum != content_checksum(payload):
        raise CheckpointError(f"checkpoint {path} is corrupted: its contents do not match the checksum written with it")
    return payload


def load_failure(err: Exception) -> str:
    """PyTorch's reason for refusing a file, without its advice to retry with ``weights_only=False``
    (which would run the code a malicious file carries) or to allow-list globals."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    reasons = [
        line
        for line in lines
        if "weights_only" not in line
        and not line.startswith(("Please", "Check the documentation", "Weights only load failed"))
    ]
    if not reasons:
        return type(err).__name__
    first = reasons[0].split(". ")[0].rstrip(".")
    return first if len(first) <= 240 else first[:240] + "..."
