"""Benchmarks behind ``softarm bench <target>``.

Each target is a module here with ``add_arguments(parser)`` and ``run(args) -> dict``; the
dict has a ``table`` (list of row dicts) and whatever summary numbers the target reports.
Speed goals are ratios measured within one run, never absolute timings in tests.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator

MACHINE_CORES: tuple[int, ...] = tuple(
    sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else range(os.cpu_count() or 1)
)
"""The cores this process could use when softarm.bench was imported, before :func:`one_core` pinned it."""


@contextlib.contextmanager
def one_core() -> Iterator[int | None]:
    """Run the block on a single core (the benchmarks are per core); yields the core.

    ``softarm bench`` wraps every target in it, so a target's ``run`` just measures.
    """
    if not hasattr(os, "sched_setaffinity"):
        yield None
        return
    cores = os.sched_getaffinity(0)
    core = min(cores)
    os.sched_setaffinity(0, {core})
    try:
        yield core
    finally:
        os.sched_setaffinity(0, cores)


def rate(work: Callable[[], int], min_seconds: float) -> float:
    """Units per second of calling ``work`` (which returns the units it did) for ``min_seconds``."""
    units, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < min_seconds:
        units += work()
    return units / elapsed


def best_rates(works: dict[str, Callable[[], int]], min_seconds: float, repeats: int) -> dict[str, float]:
    """Best rate of each work over ``repeats`` rounds; rounds interleave the works, so a load
    change on a shared machine hits every row alike instead of one row."""
    for work in works.values():
        work()
    best = dict.fromkeys(works, 0.0)
    for _ in range(repeats):
        for name, work in works.items():
            best[name] = max(best[name], rate(work, min_seconds))
    return best


def pinned_core() -> int | None:
    """The core this process is pinned to, or None when it may run on several."""
    if not hasattr(os, "sched_getaffinity"):
        return None
    cores = os.sched_getaffinity(0)
    return min(cores) if len(cores) == 1 else None
