"""Every file softarm writes appears whole or not at all.

:func:`atomic_write` writes through a temporary file, fsyncs it, and ``os.replace``s it onto
the final name (atomic within one file system), then fsyncs the directory. A process killed
at any moment leaves the old file or the new one, never a part; at worst a temporary remains,
named so that no reader takes it (``.<name>.<host>-<pid>.*.tmp`` beside the file, or in
``temp_dir`` when a reader would trip over extra files in the directory). The host and pid
in the name tell whether its writer still runs (:func:`temporary_is_stale`).

The file gets the mode a plain ``open()`` would give it, ``0o666`` less the umask (a
temporary file is created 0600), so a group-shared results folder stays readable.

A path named inside the working directory is written only where it lies inside it: a symbolic
link on the way that leads out of it (``results/tables -> /elsewhere``, planted in a folder
someone shared) is refused with :class:`OutsideWorkingDirectory` before any folder is made
(:func:`check_stays_inside`). A path named outside the working directory is the caller's choice.
"""

from __future__ import annotations

import os
import re
import socket
import tempfile
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import BinaryIO

HOST = re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname()) or "host"
"""This machine's name as it appears in temporary names."""

_WRITER = re.compile(r"\..+\.(?P<host>[A-Za-z0-9-]+)-(?P<pid>[0-9]+)\.[^.]+\.tmp")

STALE_AGE_S = 24 * 3600.0
"""A temporary untouched this long is stale whoever wrote it: a writer fills its temporary in
one go and renames it at once, in seconds to minutes; one on another host cannot be asked."""


def umask() -> int:
    """The process's umask, read without changing it where Linux tells it."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o077)  # for that instant stricter, never looser, for other threads
    os.umask(mask)
    return mask


class OutsideWorkingDirectory(ValueError):
    """A write that a symbolic link would take out of the working directory."""


def _within(path: str, folder: str) -> bool:
    return os.path.commonpath([path, folder]) == folder


def check_stays_inside(folder: str | Path, writing: str | Path | None = None) -> None:
    """Refuse ``folder`` (where ``writing`` is to be written) if it is named inside the working
    directory but a symbolic link on the way leads out of it; :class:`OutsideWorkingDirectory`
    names the link. Folders named outside the working directory are not checked."""
    try:
        cwd = os.getcwd()
    except OSError:  # the working directory is gone: nothing can be named inside it
        return
    named = os.path.join(cwd, folder)
    if not _within(os.path.abspath(named), cwd):
        return
    real_cwd = os.path.realpath(cwd)
    if _within(os.path.realpath(named), real_cwd):
        return
    link, parts = Path(folder), Path(named).parts
    for i in range(1, len(parts) + 1):  # the first link out, among the folders named in the directory
        prefix = Path(*parts[:i])
        inside = _within(os.path.abspath(prefix), cwd) and os.path.abspath(prefix) != cwd
        if inside and prefix.is_symlink() and not _within(os.path.realpath(prefix), real_cwd):
            link = Path(os.path.relpath(prefix, cwd)) if Path(cwd) in prefix.parents else prefix
            break
    raise OutsideWorkingDirectory(
        f"refusing to write {writing or folder}: {link} is a symbolic link out of the working directory {cwd}"
    )


def symlinks_out(roots: Iterable[str | Path]) -> list[Path]:
    """The symbolic links in the trees ``roots`` (relative to the working directory, each a
    folder, a link or absent) that lead out of the working directory, in walk order."""
    real_cwd = os.path.realpath(os.getcwd())
    found = []
    for root in roots:
        candidates = [Path(root)] if os.path.lexists(root) else []
        while candidates:
            path = candidates.pop()
            if path.is_symlink():
                if not _within(os.path.realpath(path), real_cwd):
                    found.append(path)
            elif path.is_dir():
                try:
                    candidates.extend(sorted(path.iterdir(), reverse=True))
                except OSError:
                    pass
    return found


def atomic_write(path: str | Path, write: Callable[[BinaryIO], object], temp_dir: str | Path | None = None) -> Path:
    """Call ``write(binary_file)`` on a temporary file, then move it onto ``path``.

    :class:`OutsideWorkingDirectory` (before anything is made) where a symbolic link would take
    the file or its temporary out of the working directory (:func:`check_stays_inside`).
    """
    path = Path(path)
    where = Path(temp_dir) if temp_dir is not None else path.parent
    check_stays_inside(path.parent, path)
    check_stays_inside(where, path)
    path.parent.mkdir(parents=True, exist_ok=True)
    where.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=where, prefix=f".{path.name}.{HOST}-{os.getpid()}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), 0o666 & ~umask())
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


def temporary_is_stale(path: Path, now: float | None = None, max_age_s: float = STALE_AGE_S) -> bool:
    """Whether no writer can still be filling the temporary ``path`` of :func:`atomic_write`.

    Stale: written on this host by a process that no longer exists, or (any name, any host)
    not modified for ``max_age_s``. A live pid keeps the file, even when the pid was reused.
    """
    try:
        age = (time.time() if now is None else now) - path.stat().st_mtime
    except FileNotFoundError:
        return False  # already renamed or removed
    if age > max_age_s:
        return True
    match = _WRITER.fullmatch(path.name)
    if match is None or match["host"] != HOST:
        return False
    try:
        os.kill(int(match["pid"]), 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # a process of another user has that pid
        pass
    return False
