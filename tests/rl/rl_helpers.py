"""Helpers shared by the learner tests."""

import os
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import yaml

from softarm.rl.precision import EMULATED_BF16_PENALTY, native_bf16

ROOT = Path(__file__).resolve().parents[2]

needs_native_bf16 = pytest.mark.skipif(
    not native_bf16(),
    reason=f"bf16 is emulated on this CPU (no AVX-512 BF16, AMX or Arm BF16), {EMULATED_BF16_PENALTY}: "
    "these bf16 trainings run where bf16 is native",
)
"""Marks a test that trains in bf16: minutes where bf16 is emulated, so it runs only where bf16 is native."""


def write_config(path: Path, budget: dict | None = None, train: dict | None = None, env: dict | None = None) -> Path:
    data = {"budgets": {"smoke": {"train": budget or {}}}, "train": train or {}, "env": env or {}}
    path.write_text(yaml.safe_dump(data))
    return path


def train_command(out: Path, config: Path, arch: str = "ppo", n: int = 2) -> list[str]:
    """``softarm train`` as a user types it, through the CLI entry point."""
    code = "import sys; from softarm.cli import main; sys.exit(main(sys.argv[1:]))"
    return [
        sys.executable,
        "-c",
        code,
        "train",
        "--arch",
        arch,
        "--n",
        str(n),
        "--seed",
        "0",
        "--budget",
        "smoke",
        "--out",
        str(out),
        "--config",
        str(config),
        "--no-progress",
    ]


def run_train(out: Path, config: Path, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        train_command(out, config, **kw),
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        timeout=300,
    )


def flip_tensor_bytes(path: Path, count: int = 8) -> None:
    """Invert ``count`` bytes in the middle of the largest tensor of a checkpoint file: torch's zip
    stores tensors uncompressed, with no check of their bytes on load."""
    with zipfile.ZipFile(path) as archive:
        info = max((i for i in archive.infolist() if "/data/" in i.filename), key=lambda i: i.file_size)
    data = bytearray(path.read_bytes())
    name_length, extra_length = struct.unpack("<HH", data[info.header_offset + 26 : info.header_offset + 30])
    start = info.header_offset + 30 + name_length + extra_length + info.file_size // 2
    for i in range(start, start + count):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))
