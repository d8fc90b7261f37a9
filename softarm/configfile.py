"""Reading the project's ``config.yaml``.

The file has one section per concern; each command takes the sections it needs and turns
them into frozen dataclasses (``from_mapping`` rejects unknown keys by name):

- ``env``: overrides of :class:`softarm.config.EnvConfig` (physics, task, disturbance, failure);
- ``train``: overrides of the PPO/MAPPO hyperparameters (``softarm.rl``);
- ``budgets``: overrides of the presets ``smoke``, ``default``, ``paper`` (:mod:`softarm.budgets`);
- ``budget``, ``grid``, ``tracking``: read by the workflow.

This module imports only :mod:`softarm.config`, so every layer can read a config; the check of
a whole workflow config, which needs the sections' owners (the learners' hyperparameters among
them), is :mod:`softarm.configcheck`'s, above them.

Numbers are read as a person writes them: PyYAML follows YAML 1.1, where ``2.0e6`` and ``1e-3``
are strings (it wants ``2.0e+6``), and Snakemake's ``--config 'env={...}'`` gives every nested
value as a string; :func:`resolve_scalars` reads those as the numbers, booleans and nulls of
YAML 1.2. ``1e3`` (an exponent, no fraction, a whole number) is the integer 1000, so it serves
for counts such as ``budgets.paper.train.updates``.

A config file is data from anywhere, so :func:`load_config` reads it strictly: at most
``MAX_CONFIG_BYTES``, no key twice in one mapping (YAML would keep the last silently), and at
most ``MAX_CONFIG_VALUES`` values once its aliases are expanded (nine levels of ten aliases,
an "alias bomb", would otherwise expand to 10^9 values in the first traversal, and hang it), and
no ``__use_yte__`` (a YTE template is code to Snakemake).
:func:`resolve_scalars` holds to the same bound, for a config Snakemake has loaded.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Any

import yaml

from softarm.config import EnvConfig, from_mapping

SECTIONS = (
    "budget",
    "grid",
    "env",
    "train",
    "budgets",
    "evaluation",
    "tracking",
    "checkpoint_minutes",
    "from_lake",
    "report",
    "study",
)
"""The top-level keys of ``config.yaml`` (workflow/schemas/config.schema.yaml describes each)."""
MAX_CONFIG_BYTES = 1 << 20
"""Largest config file read (1 MiB; config.yaml is 2 KB)."""
MAX_CONFIG_VALUES = 10_000
"""Most values (mappings, lists and scalars) a config may hold with its aliases expanded; config.yaml has 60."""
_INT = re.compile(r"[-+]?[0-9][0-9_]*")
_FLOAT = re.compile(r"[-+]?(\.[0-9]+|[0-9][0-9_]*(\.[0-9_]*)?)([eE][-+]?[0-9]+)?")
_SPECIAL = {
    **dict.fromkeys(("true", "True", "TRUE"), True),
    **dict.fromkeys(("false", "False", "FALSE"), False),
    **dict.fromkeys(("null", "Null", "NULL", "~"), None),
    **dict.fromkeys((".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF"), math.inf),
    **dict.fromkeys(("-.inf", "-.Inf", "-.INF"), -math.inf),
    **dict.fromkeys((".nan", ".NaN", ".NAN"), math.nan),
}


def resolve_scalar(text: str) -> Any:
    """``text`` as the YAML 1.2 number, boolean or null it spells, else ``text`` itself."""
    if text in _SPECIAL:
        return _SPECIAL[text]
    try:
        if _INT.fullmatch(text):
            return int(text)
        if _FLOAT.fullmatch(text):
            value = float(text)
            if "." not in text and value.is_integer():
                return int(value)
            return value
    except ValueError:  # a misplaced underscore, "1__0": left a string, so the key's check names it
        pass
    return text


def resolve_scalars(data: Any) -> Any:
    """``data`` with :func:`resolve_scalar` applied to every string value of its mappings and lists.

    ValueError if ``data`` holds more than ``MAX_CONFIG_VALUES`` values (a mapping or list that
    appears twice counts twice, as YAML aliases expand) or contains itself.
    """
    count = 0

    def resolve(value: Any, inside: tuple[int, ...]) -> Any:
        nonlocal count
        count += 1
        if count > MAX_CONFIG_VALUES:
            raise ValueError(f"config holds over {MAX_CONFIG_VALUES} values once its YAML aliases are expanded")
        if isinstance(value, (dict, list)):
            if id(value) in inside:
                raise ValueError("config contains itself (a recursive YAML alias)")
            inside = (*inside, id(value))
            if isinstance(value, dict):
                return {key: resolve(item, inside) for key, item in value.items()}
            return [resolve(item, inside) for item in value]
        return resolve_scalar(value) if isinstance(value, str) else value

    return resolve(data, ())


class _Refused(ValueError):
    """What :class:`_StrictLoader` refuses in a file, with the line it is on."""

    def __init__(self, problem: str, node: yaml.Node) -> None:
        super().__init__(f"{problem} (line {node.start_mark.line + 1})")


_DECIMAL = re.compile(r"[-+]?[1-9][0-9_]*")  # YAML 1.1 reads a leading 0 as octal, which has no digit limit


def _long_integers(node: yaml.Node, key: str, checked: set[int]) -> None:
    """Refuse an integer of more digits than Python converts (``sys.get_int_max_str_digits``), naming
    its key: the constructor's ValueError would name neither key nor file."""
    if id(node) in checked:
        return
    checked.add(id(node))
    if isinstance(node, yaml.ScalarNode):
        limit = sys.get_int_max_str_digits()
        digits = len(node.value.lstrip("+-").replace("_", ""))
        if node.tag == "tag:yaml.org,2002:int" and limit and digits > limit and _DECIMAL.fullmatch(node.value):
            raise _Refused(f"{key} is an integer of {digits} digits, over the {limit} Python reads", node)
    elif isinstance(node, yaml.MappingNode):
        for key_node, value in node.value:
            name = key_node.value if isinstance(key_node, yaml.ScalarNode) and len(key_node.value) <= 100 else "?"
            _long_integers(key_node, f"a key of {key or 'the top level'}", checked)
            _long_integers(value, f"{key}.{name}" if key else name, checked)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _long_integers(item, f"{key}[{i}]", checked)


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses a key twice in one mapping and more than
    ``MAX_CONFIG_VALUES`` values with the aliases expanded (:class:`_Refused`)."""

    def compose_document(self) -> yaml.Node:
        node = super().compose_document()
        sizes: dict[int, int] = {}

        def expanded(node: yaml.Node, inside: frozenset[int]) -> int:
            """Values under ``node`` with its aliases expanded, each shared node counted once per use."""
            if id(node) in sizes:
                return sizes[id(node)]
            if id(node) in inside:
                raise _Refused("a YAML alias refers to a node that contains it", node)
            size = 1
            if isinstance(node, (yaml.SequenceNode, yaml.MappingNode)):
                inside = inside | {id(node)}
                pairs = node.value if isinstance(node, yaml.MappingNode) else [(child,) for child in node.value]
                children = [child for pair in pairs for child in pair]
                for child in children:
                    size += expanded(child, inside)
                    if size > MAX_CONFIG_VALUES:
                        raise _Refused(
                            f"over {MAX_CONFIG_VALUES} values once its YAML aliases are expanded (an alias bomb?)", node
                        )
            sizes[id(node)] = size
            return size

        expanded(node, frozenset())
        _long_integers(node, "", set())
        return node

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict:
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":  # ``<<: *base`` merges keys, then overrides them
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                except TypeError:  # an unhashable key: the constructor names it
                    break
                if duplicate:
                    raise _Refused(f"duplicate key {key!r}", key_node)
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


def load_config(path: str | Path | None) -> dict[str, Any]:
    """The YAML mapping in ``path`` (numbers as :func:`resolve_scalars` reads them); an empty mapping for None.
    Its top-level keys must be among SECTIONS."""
    if path is None:
        return {}
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"config file {path} is a directory")
    if not path.is_file():
        raise FileNotFoundError(f"config file {path} does not exist")
    with path.open("rb") as handle:
        raw = handle.read(MAX_CONFIG_BYTES + 1)
    if len(raw) > MAX_CONFIG_BYTES:
        raise ValueError(f"config file {path} is over {MAX_CONFIG_BYTES // 2**20} MiB (a config is a few KB)")
    try:
        data = yaml.load(raw.decode("utf-8"), Loader=_StrictLoader)  # a SafeLoader: plain data only
    except UnicodeDecodeError as err:
        raise ValueError(f"config file {path} is not UTF-8 text ({err.reason} at byte {err.start})") from None
    except _Refused as err:
        raise ValueError(f"config file {path}: {err}") from None
    except RecursionError:
        raise ValueError(f"config file {path} is nested too deeply") from None
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f" (line {mark.line + 1})" if mark else ""
        raise ValueError(f"config file {path} is not valid YAML: {err.problem or err.context}{where}") from None
    except yaml.YAMLError as err:
        raise ValueError(f"config file {path} is not valid YAML: {err}".splitlines()[0]) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"config file {path} must hold a mapping at top level")
    if "__use_yte__" in data:
        # Snakemake has already evaluated such a file when this runs; refused so that no one takes
        # the template for a config (docs/workflow.md, "A published folder is data").
        raise ValueError(
            f"config file {path}: __use_yte__ is refused: Snakemake evaluates a YTE template's "
            "expressions, which runs code (a config holds plain values)"
        )
    unknown = sorted(set(data) - set(SECTIONS), key=str)
    if unknown:
        # A misplaced key (``precision: bf16`` outside ``train:``) would otherwise be ignored.
        raise ValueError(f"config file {path}: unknown top-level key {unknown[0]!r} (allowed: {', '.join(SECTIONS)})")
    return resolve_scalars(data)


def env_config(config: dict[str, Any]) -> EnvConfig:
    """The :class:`EnvConfig` of a loaded config mapping (its ``env`` section); a cross-field error
    names its keys in full (``env.disturbance.node``)."""
    try:
        return from_mapping(EnvConfig, config.get("env"), prefix="env")
    except ValueError as err:
        if str(err).startswith(("physics.", "task.", "disturbance.", "failure.", "observation.")):
            raise ValueError(f"env.{err}") from None
        raise
