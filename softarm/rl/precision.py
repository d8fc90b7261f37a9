"""Which precision a training's forward passes run in: ``train.precision`` resolved for this CPU,
and the context the forward passes run in (:func:`forward_precision`).

``auto`` (what the shipped overrides use) takes bf16 only where the CPU has native bf16 matmul
kernels (x86 AVX-512 BF16 or AMX, Arm's BF16 extension) and fp32 elsewhere: emulated bf16 is
several times slower than fp32 (docs/performance.md), so a portable setting must not force it.
A run keeps the precision it began in when it resumes, on whatever CPU (bit-identical resume).
"""

from __future__ import annotations

import contextlib
import platform
import sys
from pathlib import Path
from typing import NamedTuple

PRECISIONS = ("auto", "fp32", "bf16")
"""Values of ``train.precision``."""

EMULATED_BF16_PENALTY = (
    "7-10x slower per update than fp32 (PPO and MAPPO n = 2, AMD EPYC with AVX2 only; docs/performance.md)"
)
"""The measured cost of bf16 without native kernels, quoted by the warning."""

_warned: set[str] = set()


class Precision(NamedTuple):
    """A resolved ``train.precision``."""

    requested: str
    """The configured value: auto, fp32 or bf16."""
    effective: str
    """What the forward passes run in: fp32 or bf16."""
    reason: str
    """One line: why ``effective`` (the CPU's capability, or the resumed run's own precision)."""


def _cpu_flags() -> set[str]:
    """The CPU's feature flags from /proc/cpuinfo (empty where there is none)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() in ("flags", "Features"):
            return set(value.split())
    return set()


def native_bf16() -> bool:
    """Whether this CPU has native bf16 matmul kernels (what makes bf16 autocast faster than fp32)."""
    import torch

    if torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported():
        return True
    return platform.machine() in ("aarch64", "arm64") and "bf16" in _cpu_flags()


def cpu_capability() -> str:
    """The CPU as the timings quote it: torch's kernel capability and whether bf16 is native."""
    import torch

    native = "native bf16" if native_bf16() else "no native bf16"
    return f"{torch.backends.cpu.get_cpu_capability()}, {native}"


def resolve_precision(requested: str, native: bool | None = None) -> Precision:
    """The precision that ``requested`` means on this CPU (``native``: whether bf16 is native, probed if None)."""
    if requested not in PRECISIONS:
        raise ValueError(f"train.precision must be one of {', '.join(PRECISIONS)}, got {requested!r}")
    native = native_bf16() if native is None else native
    cpu = "this CPU has native bf16 kernels" if native else "this CPU has no native bf16 kernels"
    if requested == "auto":
        return Precision(requested, "bf16" if native else "fp32", f"auto: {cpu}")
    return Precision(requested, requested, f"set explicitly ({cpu})")


def warn_if_emulated(precision: Precision, native: bool | None = None, prefix: str = "softarm train") -> None:
    """Once per process: a warning that bf16 runs emulated here, with its measured cost."""
    if precision.effective != "bf16" or "bf16" in _warned:
        return
    if native_bf16() if native is None else native:
        return
    _warned.add("bf16")
    print(
        f"{prefix}: warning: train.precision bf16 on a CPU without native bf16 kernels is emulated, "
        f"measured {EMULATED_BF16_PENALTY}; train.precision: auto would take fp32 here",
        file=sys.stderr,
    )


def announce(precision: Precision, prefix: str = "softarm train") -> None:
    """One line on stderr: the precision the updates run in and why; then :func:`warn_if_emulated`."""
    print(f"{prefix}: precision {precision.requested} -> {precision.effective} ({precision.reason})", file=sys.stderr)
    warn_if_emulated(precision, prefix=prefix)


def forward_precision(precision: str) -> contextlib.AbstractContextManager:
    """Context of the networks' forward passes: ``bf16`` autocasts matmuls (and the Tanh on their
    bf16 outputs) to bfloat16 (AVX-512 BF16 or AMX kernels); parameters stay fp32."""
    import torch

    return torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16")
