"""The ``softarm`` command line.

Each subcommand lives in a module of :mod:`softarm.commands` that defines
``register(subparsers)``; adding a command is one line in :data:`COMMANDS`. A run imports only
its command's module, and heavy imports (torch, mlflow) stay inside the command functions, so
a workflow job does not pay for the other commands' dependencies.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = {
    "bench": "softarm.commands.bench",
    "physics": "softarm.commands.physics",
    "train": "softarm.commands.train",
    "evaluate": "softarm.commands.evaluate",
    "evaluate-curve": "softarm.commands.evaluate",
    "lake": "softarm.commands.lake",
    "report": "softarm.commands.report",
    "render": "softarm.commands.render",
    "workflow": "softarm.commands.workflow",
}
"""Command name -> the module that registers it."""


class ExactFlagParser(argparse.ArgumentParser):
    """A parser, and the parsers of its subcommands, that take each flag by its full name only:
    an abbreviation would be a second name for a flag (``--seed`` would stand for ``--seed-label``)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **{"allow_abbrev": False, **kwargs})


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with every command, or with only ``command``'s module (a job runs one
    command; registering the others would import their dependencies for nothing)."""
    parser = ExactFlagParser(
        prog="softarm",
        description="Centralised PPO vs distributed MAPPO control of a PyElastica soft arm.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    modules = [COMMANDS[command]] if command in COMMANDS else list(dict.fromkeys(COMMANDS.values()))
    for name in modules:
        importlib.import_module(name).register(subparsers)
    return parser


def os_error_text(err: OSError) -> str:
    """One line for an OSError: what failed and on which path, e.g. ``No space left on device: DIR``."""
    reason = err.strerror or " ".join(str(err).split()) or type(err).__name__
    names = [str(name) for name in (err.filename, err.filename2) if name is not None]
    return f"{reason}: {' -> '.join(names)}" if names else reason


def main(argv: list[str] | None = None) -> int:
    """Run one command; a bad input is one line on stderr and exit status 2, a failing file system
    (full, read-only, not allowed) one line naming the path and exit status 1."""
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv[0] if argv else None)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as err:
        print(f"softarm {args.command}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"softarm {args.command}: error: {os_error_text(err)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
