"""``softarm bench TARGET``: speed benchmarks (see :mod:`softarm.bench`)."""

from __future__ import annotations

import argparse
import importlib
import json

TARGETS = {
    "env": "softarm.bench.env",
    "train": "softarm.bench.train",
    "evaluate": "softarm.bench.evaluate",
    "workflow": "softarm.bench.workflow",
    "profile": "softarm.bench.profile",
    "precision": "softarm.bench.precision",
}


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "bench", help="speed benchmarks (env, train, evaluate, workflow), the learner profile, bf16 vs fp32 per tensor"
    )
    targets = parser.add_subparsers(dest="target", required=True, metavar="TARGET")
    for target, module_name in TARGETS.items():
        sub = targets.add_parser(target, help=f"benchmark {target}")
        sub.add_argument(
            "--format", choices=("table", "json"), default="table", help="a Markdown table, or JSON (default table)"
        )
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError:
            sub.set_defaults(func=_missing(target))
            continue
        module.add_arguments(sub)
        sub.set_defaults(func=_runner(module))


def _missing(target: str):
    def func(args: argparse.Namespace) -> int:
        raise ValueError(f"bench target {target!r} is not available in this installation")

    return func


def _runner(module):
    def func(args: argparse.Namespace) -> int:
        from softarm.bench import one_core

        with one_core():
            result = module.run(args)
        if args.format == "json":
            print(json.dumps(result, indent=2))
        else:
            print(format_table(result["table"]))
            for key, value in result.items():
                if key != "table":
                    print(f"{key}: {value}")
        return 0

    return func


def format_table(rows: list[dict]) -> str:
    """A Markdown table of row dicts (the form README embeds)."""
    if not rows:
        return "(no rows)"
    columns = list(rows[0])
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(row.get(c, "")) for c in columns) + " |" for row in rows]
    return "\n".join(lines)
