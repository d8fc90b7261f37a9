"""What else differs between two sets of runs compared for one factor.

A comparison names its factor (the arch, a reward, a lake's label). Every other key of the runs'
provenance (:data:`~softarm.rl.provenance.PROVENANCE_KEYS`: precision, CPU, torch, code,
configuration, budget, observation, messages, reward) and the evaluation mode is compared
between the two sets; :func:`confound_note` prints under the comparison's table what differs,
and words the result as an association when anything does. A value nobody recorded
(``unknown``) cannot be shown equal, so it counts as a difference.

The scripted controller has no training: only its evaluation mode is compared.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import polars as pl
import yaml

from softarm.config import BASELINES
from softarm.lake.query import table_files
from softarm.report.data import read_table
from softarm.rl.provenance import PROVENANCE_KEYS, UNKNOWN, from_summary

RUN_KEYS = ("arch", "n", "seed")
EVALUATION = "evaluation"
"""The key of the evaluation mode beside the provenance keys: ``sampled`` or ``mean action``."""
SHOWN = {
    "code_hash": "code",
    "config_hash": "config",
    "cpu_capability": "CPU kernels",
    "cpu_model": "CPU",
    "torch_version": "torch",
    EVALUATION: "evaluation mode",
}
"""How the note names a key (the rest by their own names)."""
NOT_COMPARED = {"cpu_model"}
"""Keys listed for the record but not a confound by themselves: two CPUs with the same kernels
(``cpu_capability``) run the same arithmetic."""


def read_provenance(lake: str | Path) -> pl.DataFrame:
    """One row per training of the lake at ``lake`` (a workflow directory's or published folder's
    ``results/lake``): :data:`RUN_KEYS` and :data:`~softarm.rl.provenance.PROVENANCE_KEYS`. From
    the lake's ``provenance`` table where it has the training, else from the training's
    ``results/runs/.../train_summary.json`` beside the lake, the folder's ``manifest.json`` and
    its ``results/config/train.yaml`` (:func:`~softarm.rl.provenance.from_summary`)."""
    lake = Path(lake)
    rows = {}
    if table_files(lake, "provenance"):
        for row in read_table(lake, "provenance").iter_rows(named=True):
            rows[tuple(row[k] for k in RUN_KEYS)] = row
    manifest_path, config_path = lake.parent.parent / "manifest.json", lake.parent / "config" / "train.yaml"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    config = yaml.safe_load(config_path.read_text()) if config_path.is_file() else None
    for path in sorted((lake.parent / "runs").glob("*/n*/seed*/train_summary.json")):
        try:
            summary = json.loads(path.read_text())
            key = (str(summary["arch"]), int(summary["n"]), int(summary["seed"]))
        except (OSError, ValueError, KeyError, TypeError):
            raise ValueError(f"{path} is not a training summary") from None
        rows.setdefault(key, dict(zip(RUN_KEYS, key)) | from_summary(summary, manifest, config))
    schema = {"arch": pl.Utf8, "n": pl.Int64, "seed": pl.Int64} | {k: pl.Utf8 for k in PROVENANCE_KEYS}
    return pl.DataFrame([{k: row[k] for k in schema} for row in rows.values()], schema=schema)


def evaluation_modes(episodes: pl.DataFrame) -> pl.DataFrame:
    """(arch, n, seed, evaluation) of every run the episodes hold: ``mean action`` or ``sampled``."""
    return (
        episodes.select(*RUN_KEYS, "deterministic")
        .unique()
        .with_columns(
            pl.when(pl.col("deterministic")).then(pl.lit("mean action")).otherwise(pl.lit("sampled")).alias(EVALUATION)
        )
        .drop("deterministic")
    )


def run_records(
    provenance: pl.DataFrame, episodes: pl.DataFrame | None, arch: str, ns: Iterable[int] | None = None
) -> list[dict[str, str]]:
    """The provenance (and evaluation mode, given ``episodes``) of each run of ``arch`` (at ``ns``);
    a baseline's runs have their evaluation mode only, and a training nothing recorded ``unknown``."""
    keep = pl.col("arch") == arch
    if ns is not None:
        keep &= pl.col("n").is_in(list(ns))
    if episodes is None:
        return [dict(row) for row in provenance.filter(keep).iter_rows(named=True)]
    modes = evaluation_modes(episodes.filter(keep))
    if arch in BASELINES:
        return [{EVALUATION: mode} for mode in modes[EVALUATION].to_list()]
    runs = modes.join(provenance, on=list(RUN_KEYS), how="left")
    return [{k: UNKNOWN if v is None else v for k, v in row.items()} for row in runs.iter_rows(named=True)]


def differences(
    x: Sequence[Mapping[str, str]], y: Sequence[Mapping[str, str]], factor: Iterable[str] = ()
) -> dict[str, tuple[list[str], list[str]]]:
    """The keys other than ``factor`` whose values differ between the runs ``x`` and ``y``
    (each run a mapping key -> value), with each side's distinct values, sorted. A key counts
    as differing when the two sides hold different sets of values or either holds ``unknown``;
    a key one side lacks altogether (the scripted controller's training keys) is not compared."""
    factor = set(factor)
    keys = [k for k in (*PROVENANCE_KEYS, EVALUATION) if k not in factor and k not in NOT_COMPARED]
    found = {}
    for key in keys:
        xs = sorted({str(run[key]) for run in x if key in run})
        ys = sorted({str(run[key]) for run in y if key in run})
        if not xs or not ys:
            continue
        if xs != ys or UNKNOWN in xs or len(xs) > 1:
            found[key] = (xs, ys)
    # One known commit on both sides is one code, when the code's hash was not recorded yet.
    if "commit" not in found and found.get("code_hash") == ([UNKNOWN], [UNKNOWN]) and "commit" not in factor:
        del found["code_hash"]
    return found


def confound_note(x_name: str, y_name: str, factor: str, diffs: Mapping[str, tuple[list[str], list[str]]]) -> str:
    """One paragraph for under a comparison of ``x_name`` with ``y_name`` named after ``factor``:
    what else differs and what was not recorded (so the result is an association), or that
    nothing else differs."""
    if not diffs:
        return (
            f"*{x_name} against {y_name}:* nothing but {factor} differs in what the runs recorded "
            "(precision, CPU kernels, torch, code, config, budget, observation, messages, reward, evaluation mode)."
        )
    unknown = [SHOWN.get(key, key) for key, (xs, ys) in diffs.items() if UNKNOWN in xs + ys]
    known = "; ".join(
        f"{SHOWN.get(key, key)} ({x_name}: {', '.join(xs)}; {y_name}: {', '.join(ys)})"
        for key, (xs, ys) in diffs.items()
        if UNKNOWN not in xs + ys
    )
    parts = [f"{known} differ" if known else "", f"{', '.join(unknown)} not recorded" if unknown else ""]
    return (
        f"*{x_name} against {y_name}: besides {factor}, {' and '.join(p for p in parts if p)}*, so the "
        f"difference is an association with all of these, not the effect of {factor} alone."
    )


def pair_notes(
    provenance: pl.DataFrame,
    episodes: pl.DataFrame,
    pairs: Iterable[tuple[str, str]],
    factor: str = "arch",
    factor_keys: Iterable[str] = (),
) -> str:
    """A "What else differs" section for the (X, Y) ``pairs`` of archs the episodes hold, each
    compared for ``factor`` (its own provenance keys: ``factor_keys``)."""
    present = set(episodes["arch"].unique().to_list())
    lines = []
    for x, y in pairs:
        if x in present and y in present:
            diffs = differences(run_records(provenance, episodes, x), run_records(provenance, episodes, y), factor_keys)
            lines.append(f"- {confound_note(x, y, factor, diffs)}")
    if not lines:
        return ""
    return "\n".join(["**What else differs** between the runs compared (their recorded provenance):", *lines])
