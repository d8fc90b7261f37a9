"""Subcommands of the ``softarm`` CLI, one module each (see :mod:`softarm.cli`)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def writing(path: str | Path) -> Iterator[None]:
    """Name ``path`` (what the block writes: a run folder, a lake) in an OSError that names no file
    itself (a full disk fails a buffered write with no name), and give the OSError under PyTorch's
    RuntimeError for a failed write (``[enforce fail at inline_container.cc] unexpected pos``)
    instead, so that :func:`softarm.cli.main` reports it in one line."""
    try:
        yield
    except OSError as err:
        if err.filename is None:
            err.filename = str(path)
        raise
    except RuntimeError as err:
        cause = err.__context__
        if not isinstance(cause, OSError):
            raise
        if cause.filename is None:
            cause.filename = str(path)
        raise cause from None
