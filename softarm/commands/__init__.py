"""Subcommands of the ``softarm`` CLI, one module each (see :mod:`softarm.cli`)."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path

MAX_BOOT = 1_000_000
"""Most bootstrap draws ``--n-boot`` takes (the schema's ``report.n_boot``)."""


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``low..high``, or argparse's error naming the flag
    (``argument --n-boot: must be an integer in 1..1000000, got 0``) instead of a traceback from
    whatever the value would reach (an IndexError at 0 draws, a MemoryError at 10^8 bins)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            shown = text if len(text) <= 40 else f"{text[:20]}... ({len(text)} characters)"
            raise argparse.ArgumentTypeError(f"must be an integer in {low}..{high}, got {shown}")
        return value

    return parse


def add_n_boot(parser: argparse.ArgumentParser) -> None:
    """``--n-boot``, the bootstrap draws of a report's intervals, checked where it is parsed."""
    parser.add_argument(
        "--n-boot",
        type=bounded_int(1, MAX_BOOT),
        default=1000,
        help=f"bootstrap draws, 1..{MAX_BOOT} (default: %(default)s)",
    )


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
