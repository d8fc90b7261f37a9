"""Checked fields of the frozen config dataclasses, and their passage from and to plain mappings.

A dataclass states each numeric field's sane :class:`Range` in its ``RANGES`` and checks them, its
choices and its intervals in ``__post_init__`` (:func:`check_ranges`, :func:`check_choices`,
:func:`check_interval`). :func:`from_mapping` builds it from a config section, rejecting unknown
keys and wrong types by their dotted name; :func:`to_dict` gives the plain mapping back.
The env's parameter sets, the budgets (:mod:`softarm.budgets`) and the hyperparameters
(:mod:`softarm.rl.hparams`) are built this way.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar


def _number(value: float) -> str:
    """``value`` as a range names it: 100, 0.5, 1e6, 1e-9."""
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value == int(value) and abs(value) < 1e5:
        return str(int(value))
    if 1e-3 <= abs(value) < 1e5:
        return f"{value:g}"
    mantissa, exponent = f"{value:e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


@dataclass(frozen=True)
class Range:
    """The sane values of a numeric config field: ``low`` to ``high``, both finite.

    Generous, so that no study is refused, but finite, so that a value that would overflow, take
    all memory or never end inside a job (``f_max: 1e308``, ``actor_hidden: 1e9``) is refused
    when the config is read, naming the key.
    """

    low: float
    high: float
    open_low: bool = False
    """``low`` itself excluded (a length, a step size: > 0)."""
    unbounded: bool = False
    """-inf and inf are accepted too (a bound that may be absent, ``train.log_std_min``)."""

    def text(self, integer: bool = False) -> str:
        """``1..8192`` for an integer field, ``(0, 100]`` for a number."""
        if integer:
            return f"{int(self.low)}..{int(self.high)}"
        bounds = f"{'(' if self.open_low else '['}{_number(self.low)}, {_number(self.high)}]"
        return f"{bounds} or +-inf" if self.unbounded else bounds

    def check(self, key: str, value: Any, integer: bool = False) -> None:
        """ValueError naming ``key`` unless ``value`` is a number (an integer if ``integer``) in the range."""
        kind = "an integer in" if integer else "a number in"
        if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
            raise ValueError(f"{key} must be {kind} {self.text(integer)}, got {value!r}")
        if self.unbounded and isinstance(value, float) and math.isinf(value):
            return
        above = value > self.low if self.open_low else value >= self.low
        finite = isinstance(value, int) or math.isfinite(value)  # an int of any size compares exactly
        if not (finite and above and value <= self.high):
            raise ValueError(f"{key} must be {kind if integer else 'in'} {self.text(integer)}, got {value!r}")


def check_choices(obj: Any, prefix: str, choices: Mapping[str, tuple[str, ...]]) -> None:
    """ValueError naming ``prefix.field`` unless each field of ``choices`` holds one of its names."""
    for name, names in choices.items():
        if getattr(obj, name) not in names:
            raise ValueError(f"{prefix}.{name} must be one of {', '.join(names)}; got {getattr(obj, name)!r}")


def check_interval(key: str, pair: tuple[float, float] | None) -> None:
    """ValueError naming ``key`` unless ``pair`` is None or [low, high] with low <= high."""
    if pair is not None and not pair[0] <= pair[1]:
        raise ValueError(f"{key} must be [low, high] with low <= high, got {list(pair)}")


def check_ranges(obj: Any, prefix: str) -> None:
    """Check every field of the dataclass ``obj`` named in its ``RANGES`` (each element of a tuple;
    None passes where the field is optional); ValueError names ``prefix.field``."""
    hints = typing.get_type_hints(type(obj))
    for name, bounds in type(obj).RANGES.items():
        value, hint = getattr(obj, name), hints[name]
        if value is None and type(None) in typing.get_args(hint):
            continue
        if isinstance(value, tuple):
            for i, element in enumerate(value):
                bounds.check(f"{prefix}.{name}[{i}]", element)
        else:
            bounds.check(f"{prefix}.{name}", value, integer=int in (hint, *typing.get_args(hint)))


T = TypeVar("T")


def _coerce(value: Any, annotation: Any, key: str) -> Any:
    """Check ``value`` against a field annotation (the few kinds used above) and convert it."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(annotation)
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _coerce(value, inner, key)
    if origin is tuple:
        args = typing.get_args(annotation)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise ValueError(f"{key} must be a list of {len(args)} numbers, got {value!r}")
        return tuple(_coerce(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{key} must be a number, got {value!r}")
        try:
            return float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise ValueError(f"{key} must be a number, got an integer of {len(str(value))} digits") from None
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{key} must be an integer, got {value!r}")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{key} must be true or false, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ValueError(f"{key} must be a string, got {value!r}")
        return value
    if dataclasses.is_dataclass(annotation):
        return from_mapping(annotation, value, prefix=key)
    raise TypeError(f"unsupported annotation {annotation!r} for {key}")


def from_mapping(cls: type[T], values: Mapping[str, Any] | None, prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from defaults overridden by ``values``.

    Unknown keys and wrongly typed values raise ``ValueError`` naming the dotted key.
    """
    if values is None:
        return cls()
    if not isinstance(values, Mapping):
        raise ValueError(f"{prefix or cls.__name__} must be a mapping, got {values!r}")
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known, key=str)  # a YAML key may be a number: `1: 2` beside `foo: 3`
    if unknown:
        where = f"{prefix}." if prefix else ""
        raise ValueError(f"unknown key {where}{unknown[0]!s} (allowed: {', '.join(sorted(known))})")
    kwargs = {
        name: _coerce(value, hints[name], f"{prefix}.{name}" if prefix else name) for name, value in values.items()
    }
    try:
        return cls(**kwargs)
    except ValueError as err:  # "task.f_max must be ..." of the section env.task: named in full
        outer, _, own = prefix.rpartition(".")
        if outer and str(err).startswith(f"{own}."):
            raise ValueError(f"{outer}.{err}") from None
        raise


def to_dict(obj: Any) -> dict[str, Any]:
    """Plain nested dict (tuples as lists) of a config dataclass, for YAML, MLflow and hashing."""

    def plain(v: Any) -> Any:
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return plain(dataclasses.asdict(obj))
