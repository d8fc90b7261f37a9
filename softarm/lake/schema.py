"""Every table of the results lake, defined once.

The lake is hive-partitioned Parquet: ``<root>/<table>/<key>=<value>/.../<file>.parquet``.
Partition keys live only in the directory names (readers with hive partitioning add them
as columns); the files hold the columns below. :func:`check_table` is applied to every
table before it is written, so a file in the lake always has exactly its table's schema.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from softarm.config import ARCHS, BASELINES, MAX_SECTIONS, PROVENANCE_KEYS, SCENARIOS, SEED_MAX

INT64_MAX = 2**63 - 1
"""The largest integer a partition key or an int64 column holds."""

PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
"""What a name partition value (arch, scenario) is: read by every reader as written."""


@dataclass(frozen=True)
class TableSpec:
    name: str
    partition_keys: tuple[str, ...]
    schema: pa.Schema
    """Columns stored in each file (the partition keys excluded)."""
    added: tuple[str, ...] = ()
    """Nullable columns that files written before they existed lack; readers see nulls there."""

    def partition_dir(self, **values: object) -> str:
        """Relative directory ``name/k1=v1/k2=v2/...`` of one partition; every key is required."""
        missing = [k for k in self.partition_keys if k not in values]
        extra = sorted(set(values) - set(self.partition_keys))
        if missing or extra:
            raise ValueError(
                f"{self.name} partition needs exactly {self.partition_keys}; missing {missing}, extra {extra}"
            )
        parts = [self.name]
        for key in self.partition_keys:
            value = str(values[key])
            if not value or "/" in value or "=" in value or value.startswith((".", "_")):
                raise ValueError(f"partition value {key}={value!r} is not a valid directory name")
            check_partition_value(key, values[key])
            parts.append(f"{key}={value}")
        return "/".join(parts)


CELL_KEYS = ("arch", "n", "seed", "scenario", "update")
"""Partition keys of the evaluation tables: one evaluated cell (seed is the training seed)."""

EPISODES = TableSpec(
    name="episodes",
    partition_keys=CELL_KEYS,
    schema=pa.schema(
        [
            pa.field("episode", pa.int64(), nullable=False),
            pa.field("eval_seed", pa.int64(), nullable=False),
            pa.field("deterministic", pa.bool_(), nullable=False),
            pa.field("success", pa.bool_(), nullable=False),
            pa.field("unstable", pa.bool_(), nullable=False),
            pa.field("truncated", pa.bool_(), nullable=False),
            pa.field("episode_length", pa.int64(), nullable=False),
            pa.field("final_distance", pa.float64(), nullable=False),
            pa.field("min_distance", pa.float64(), nullable=False),
            pa.field("mean_action_magnitude", pa.float64(), nullable=False),
            pa.field("return", pa.float64(), nullable=False),
            pa.field("onset_step", pa.int64()),
            pa.field("settling_time", pa.int64()),
            pa.field("failed_actuator", pa.int64()),
            pa.field("failure_step", pa.int64()),
            pa.field("saturation", pa.float64()),
            # The episode's own task (softarm.envs.task): its target at the start, the target's arc
            # angles (null for the fixed target), a perturbed start's bend (null at rest), the push
            # drawn (null outside the disturbance scenario), and the tracking and hold metrics.
            pa.field("target_x", pa.float64()),
            pa.field("target_y", pa.float64()),
            pa.field("target_z", pa.float64()),
            pa.field("target_theta", pa.float64()),
            pa.field("target_phi", pa.float64()),
            pa.field("start_theta", pa.float64()),
            pa.field("start_phi", pa.float64()),
            pa.field("push_impulse", pa.float64()),
            pa.field("push_angle", pa.float64()),
            pa.field("settle_step", pa.int64()),
            pa.field("mean_distance", pa.float64()),
            pa.field("within_fraction", pa.float64()),
        ]
    ),
    added=(
        "saturation",
        "target_x",
        "target_y",
        "target_z",
        "target_theta",
        "target_phi",
        "start_theta",
        "start_phi",
        "push_impulse",
        "push_angle",
        "settle_step",
        "mean_distance",
        "within_fraction",
    ),
)
"""``settle_step``: the control step (1-based) at which the tip entered the success ball for the stay that
made the episode a success (its length under ``reach``, length - hold_steps + 1 under ``hold``; null
without a success). ``mean_distance``: the tip-target distance averaged over the episode's steps [m];
``within_fraction``: the fraction of its steps that ended with the tip within the success radius."""

STEPS = TableSpec(
    name="steps",
    partition_keys=CELL_KEYS,
    schema=pa.schema(
        [
            pa.field("episode", pa.int64(), nullable=False),
            pa.field("eval_seed", pa.int64(), nullable=False),
            pa.field("deterministic", pa.bool_(), nullable=False),
            pa.field("step", pa.int64(), nullable=False),
            pa.field("time_s", pa.float64(), nullable=False),
            pa.field("tip_x", pa.float64(), nullable=False),
            pa.field("tip_y", pa.float64(), nullable=False),
            pa.field("tip_z", pa.float64(), nullable=False),
            pa.field("distance", pa.float64(), nullable=False),
            pa.field("reward", pa.float64()),
            pa.field("action_magnitude", pa.float64(), nullable=False),
            pa.field("forces", pa.list_(pa.float64()), nullable=False),
            pa.field("nodes", pa.list_(pa.float64()), nullable=False),
            pa.field("target_x", pa.float64()),
            pa.field("target_y", pa.float64()),
            pa.field("target_z", pa.float64()),
        ]
    ),
    added=("target_x", "target_y", "target_z"),
)
"""``target_x/y/z``: the target at the step [m] (it moves with ``task.target_mode: moving``)."""

TRAINING_TIMING_COLUMNS = ("wall_time_s", "env_steps_per_s", "samples_per_s")
"""Columns of :data:`TRAINING` read off the clock; every other column is reproducible bit for bit."""

TRAINING = TableSpec(
    name="training",
    partition_keys=("arch", "n", "seed"),
    schema=pa.schema(
        [pa.field("update", pa.int64(), nullable=False), pa.field("env_steps", pa.int64(), nullable=False)]
        + [
            pa.field(name, pa.float64())
            for name in (
                "wall_time_s",
                "mean_return",
                "success_rate",
                "episode_length",
                "entropy",
                "policy_loss",
                "value_loss",
                "approx_kl",
                "clip_fraction",
                "explained_variance",
                "env_steps_per_s",
                "samples_per_s",
            )
        ]
    ),
)
"""One row per PPO update of a training run: the run's ``metrics.parquet`` (:class:`softarm.rl.rundir.RunDir`)
has exactly these columns, in this order; :mod:`softarm.rl.train` takes its metric names from here."""

PROVENANCE = TableSpec(
    name="provenance",
    partition_keys=("arch", "n", "seed"),
    schema=pa.schema([pa.field(name, pa.string(), nullable=False) for name in PROVENANCE_KEYS]),
)
"""One row per training: what could confound a comparison with others (``PROVENANCE_KEYS``),
``unknown`` where the training did not record it."""

TABLES = {spec.name: spec for spec in (EPISODES, STEPS, TRAINING, PROVENANCE)}

PARTITION_TYPES = {
    "arch": pa.string(),
    "n": pa.int64(),
    "seed": pa.int64(),
    "scenario": pa.string(),
    "update": pa.int64(),
}
"""Type of each partition key as a column (readers are told, so a lake of one arch reads like any other)."""


def partition_range(key: str) -> tuple[int, int]:
    """The values an integer partition key may take: what every reader reads as it was written."""
    return {"n": (1, MAX_SECTIONS), "seed": (0, SEED_MAX)}.get(key, (0, INT64_MAX))


def partition_names(key: str) -> tuple[str, ...]:
    """The values a name partition key may take."""
    return {"arch": (*ARCHS, *BASELINES), "scenario": SCENARIOS}[key]


def check_partition_value(key: str, value: object) -> None:
    """ValueError naming ``key`` unless ``value`` is one it may take (:func:`partition_range`,
    :func:`partition_names`); checked before a partition is written, so none can poison the lake."""
    if pa.types.is_integer(PARTITION_TYPES[key]):
        low, high = partition_range(key)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
            raise ValueError(f"lake partition {key}={value!r} must be an integer in {low}..{high}")
    elif value not in partition_names(key):
        raise ValueError(f"lake partition {key}={value!r} must be one of {', '.join(partition_names(key))}")


COLUMN_RANGES = {
    "episode": (0, INT64_MAX),
    "eval_seed": (0, SEED_MAX),
    "step": (0, INT64_MAX),
    "update": (0, INT64_MAX),
    "env_steps": (0, INT64_MAX),
}
"""The values of the integer columns that identify a row (checked on write, like the types)."""


def partition_schema(spec: TableSpec) -> pa.Schema:
    return pa.schema([pa.field(key, PARTITION_TYPES[key]) for key in spec.partition_keys])


def schema_mismatch(spec: TableSpec, schema: pa.Schema) -> str | None:
    """Why a file's ``schema`` is not ``spec``'s (names and types; order aside), or None."""
    names = schema.names
    missing = [f.name for f in spec.schema if f.name not in names and f.name not in spec.added]
    extra = [c for c in names if c not in spec.schema.names]
    if missing or extra:
        return f"{spec.name} table: missing columns {missing}, unexpected columns {extra}"
    for field in spec.schema:
        if field.name not in names:
            continue
        got = schema.field(field.name).type
        if got != field.type:
            return f"{spec.name}.{field.name} must be {field.type}, got {got}"
    return None


def check_table(spec: TableSpec, table: pa.Table) -> pa.Table:
    """``table`` with its columns in ``spec`` order; ValueError naming the first mismatch.

    Types must match exactly (no silent casts), non-nullable columns must hold no nulls, and the
    columns of :data:`COLUMN_RANGES` must lie in their range; a column of ``spec.added`` that
    ``table`` lacks is written as nulls.
    """
    problem = schema_mismatch(spec, table.schema)
    if problem:
        raise ValueError(problem)
    for name in spec.added:
        if name not in table.column_names:
            table = table.append_column(spec.schema.field(name), pa.nulls(table.num_rows, spec.schema.field(name).type))
    for field in spec.schema:
        column = table.column(field.name)
        if not field.nullable and column.null_count:
            raise ValueError(f"{spec.name}.{field.name} must not hold nulls ({column.null_count} found)")
        if field.name in COLUMN_RANGES and len(column) > column.null_count:
            low, high = COLUMN_RANGES[field.name]
            bounds = pc.min_max(column).as_py()
            if bounds["min"] < low or bounds["max"] > high:
                raise ValueError(
                    f"{spec.name}.{field.name} must be in {low}..{high}, got {bounds['min']}..{bounds['max']}"
                )
    return table.select(spec.schema.names).cast(spec.schema)
