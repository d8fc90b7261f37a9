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


def labelled_lake(option: str, value: str) -> tuple[str, Path]:
    """``LABEL=LAKE`` of ``option`` (``--base``, ``--setting``) as (label, lake): a ValueError names
    the option for a malformed one, a FileNotFoundError for a lake that does not exist."""
    from softarm.report.compare import LABEL

    label, sep, lake = value.partition("=")
    if not sep or not LABEL.fullmatch(label):
        raise ValueError(f"{option} {value!r}: expected LABEL=LAKE with a lower-case LABEL such as fp32=results/lake")
    if not Path(lake).is_dir():
        raise FileNotFoundError(f"{option} lake {lake} does not exist")
    return label, Path(lake)
