"""The ``softarm`` command line.

Each subcommand lives in a module of :mod:`softarm.commands` that defines
``register(subparsers)``; the module is imported only when listed here, so adding a command
is one line. Heavy imports (torch, mlflow) stay inside the command functions, so
``softarm --help`` is fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = [
    "softarm.commands.bench",
    "softarm.commands.physics",
    "softarm.commands.train",
    "softarm.commands.evaluate",
    "softarm.commands.lake",
    "softarm.commands.report",
    "softarm.commands.render",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="softarm",
        description="Centralised PPO vs distributed MAPPO control of a PyElastica soft arm.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit status 2."""


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (UsageError, ValueError, FileNotFoundError) as err:
        print(f"softarm {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
