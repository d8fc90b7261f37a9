"""Every file softarm writes appears whole or not at all.

:func:`atomic_write` writes through a temporary file, fsyncs it, and ``os.replace``s it onto
the final name (atomic within one file system), then fsyncs the directory. A process killed
at any moment leaves the old file or the new one, never a part; at worst a temporary remains,
named so that no reader takes it (``.<name>.*.tmp`` beside the file, or any name in
``temp_dir`` when a reader would trip over extra files in the directory).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def atomic_write(path: str | Path, write: Callable[[BinaryIO], object], temp_dir: str | Path | None = None) -> Path:
    """Call ``write(binary_file)`` on a temporary file, then move it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    where = Path(temp_dir) if temp_dir is not None else path.parent
    where.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=where, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Atomically write ``text`` (UTF-8) to ``path``."""
    return atomic_write(path, lambda handle: handle.write(text.encode()))
