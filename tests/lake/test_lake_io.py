"""Lake schemas are enforced on write; writes are atomic; polars and DuckDB read the lake as is."""

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import duckdb
import polars as pl
import pyarrow as pa
import pytest

from softarm.lake.io import remove_stale_temporaries, write_table
from softarm.lake.query import table_files
from softarm.lake.schema import EPISODES, STEPS, TRAINING, check_table

CELL = {"arch": "ppo", "n": 4, "seed": 0, "scenario": "nominal", "update": 200}


def episodes_table(count: int, start: int = 0) -> pa.Table:
    columns = {}
    for field in EPISODES.schema:
        if field.name == "episode":
            columns[field.name] = pa.array(range(start, start + count), pa.int64())
        elif pa.types.is_boolean(field.type):
            columns[field.name] = pa.array([False] * count)
        elif pa.types.is_integer(field.type):
            columns[field.name] = pa.array([7] * count if not field.nullable else [None] * count, field.type)
        else:
            columns[field.name] = pa.array([0.5] * count, field.type)
    return pa.table(columns)


def training_table(count: int) -> pa.Table:
    return pa.table(
        {
            f.name: pa.array(range(count), f.type)
            if f.name in ("update", "env_steps")
            else pa.array([0.5] * count, f.type)
            for f in TRAINING.schema
        }
    )


def test_partition_directory_and_file(tmp_path):
    path = write_table(tmp_path, EPISODES, CELL, "part-000000-000009.parquet", episodes_table(10))
    assert path == tmp_path / "episodes/arch=ppo/n=4/seed=0/scenario=nominal/update=200/part-000000-000009.parquet"
    assert [p.name for p in path.parent.iterdir()] == [path.name]
    assert list((tmp_path / ".tmp").iterdir()) == []


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda t: t.set_column(0, "episode", t.column("episode").cast(pa.int32())), "episodes.episode must be int64"),
        (lambda t: t.drop_columns(["success"]), "missing columns ['success']"),
        (lambda t: t.append_column("extra", pa.array([1.0] * t.num_rows)), "unexpected columns ['extra']"),
        (
            lambda t: t.set_column(
                t.schema.get_field_index("final_distance"),
                "final_distance",
                pa.array([None] * t.num_rows, pa.float64()),
            ),
            "must not hold nulls",
        ),
    ],
)
def test_schema_rejects_wrong_tables_and_writes_nothing(tmp_path, mutate, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        write_table(tmp_path, EPISODES, CELL, "part-0.parquet", mutate(episodes_table(3)))
    assert not any(p.is_file() for p in tmp_path.rglob("*"))
    assert not (tmp_path / "episodes").exists()


def test_partition_keys_and_names_are_checked(tmp_path):
    with pytest.raises(ValueError, match="missing \\['update'\\]"):
        write_table(
            tmp_path, EPISODES, {k: v for k, v in CELL.items() if k != "update"}, "p.parquet", episodes_table(1)
        )
    with pytest.raises(ValueError, match="not a valid directory name"):
        write_table(tmp_path, EPISODES, {**CELL, "arch": "a/b"}, "p.parquet", episodes_table(1))
    with pytest.raises(ValueError, match="ending in .parquet"):
        write_table(tmp_path, EPISODES, CELL, ".hidden.parquet", episodes_table(1))


@pytest.mark.parametrize(
    ("spec", "changes", "message"),
    [
        (
            EPISODES,
            {"seed": 99999999999999999999},
            "lake partition seed=99999999999999999999 must be an integer in 0..4294967295",
        ),
        (EPISODES, {"seed": -5}, "lake partition seed=-5 must be an integer in 0..4294967295"),
        (EPISODES, {"update": 2**63}, f"lake partition update={2**63} must be an integer in 0..{2**63 - 1}"),
        (EPISODES, {"n": 13}, "lake partition n=13 must be an integer in 1..12"),
        (EPISODES, {"n": True}, "lake partition n=True must be an integer in 1..12"),
        (EPISODES, {"n": "4"}, "lake partition n='4' must be an integer in 1..12"),
        (
            EPISODES,
            {"arch": "sac"},
            "lake partition arch='sac' must be one of ppo, mappo, ippo, mappo_nomsg, ppo_shaped, mappo_team, "
            "random, scripted",
        ),
        (
            EPISODES,
            {"scenario": "windy"},
            "lake partition scenario='windy' must be one of nominal, disturbance, actuator_failure",
        ),
        (TRAINING, {"seed": 2**32}, "lake partition seed=4294967296 must be an integer in 0..4294967295"),
    ],
)
def test_partition_values_are_checked_before_anything_is_written(tmp_path, spec, changes, message):
    cell = {**CELL, **changes} if spec is EPISODES else {"arch": "ppo", "n": 4, "seed": 0, **changes}
    table = episodes_table(1) if spec is EPISODES else training_table(1)
    with pytest.raises(ValueError) as err:
        write_table(tmp_path, spec, cell, "part-0.parquet", table)
    assert str(err.value) == message
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("column", "value", "message"),
    [
        ("eval_seed", 2**32, "episodes.eval_seed must be in 0..4294967295, got 4294967296..4294967296"),
        ("eval_seed", -1, "episodes.eval_seed must be in 0..4294967295, got -1..-1"),
        ("episode", -3, f"episodes.episode must be in 0..{2**63 - 1}, got -3..-3"),
    ],
)
def test_identity_columns_are_checked_before_anything_is_written(tmp_path, column, value, message):
    table = episodes_table(2)
    table = table.set_column(table.schema.get_field_index(column), column, pa.array([value] * 2, pa.int64()))
    with pytest.raises(ValueError) as err:
        write_table(tmp_path, EPISODES, CELL, "part-0.parquet", table)
    assert str(err.value) == message
    assert list(tmp_path.iterdir()) == []


def test_check_table_orders_columns():
    table = episodes_table(2)
    shuffled = table.select(list(reversed(table.column_names)))
    assert check_table(EPISODES, shuffled).schema == EPISODES.schema
    assert STEPS.schema.names[:4] == ["episode", "eval_seed", "deterministic", "step"]
    assert TRAINING.partition_keys == ("arch", "n", "seed")


KILLED_WRITER = textwrap.dedent(
    """
    import os, sys, time
    import pyarrow as pa
    sys.path.insert(0, {tests!r})
    from test_lake_io import CELL, episodes_table
    from softarm.lake.io import write_table
    from softarm.lake.schema import EPISODES
    root = sys.argv[1]
    write_table(root, EPISODES, CELL, "part-000000-000009.parquet", episodes_table(10))
    real_fsync = os.fsync
    def slow_fsync(fd):
        # The data of the second file is in its temporary; hold here until killed.
        print("writing", flush=True)
        time.sleep(60)
    os.fsync = slow_fsync
    write_table(root, EPISODES, CELL, "part-000010-200009.parquet", episodes_table(200000, 10))
    """
)


def test_sigkill_during_write_leaves_no_file_readers_take(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(KILLED_WRITER.format(tests=str(Path(__file__).parent)))
    lake = tmp_path / "lake"
    proc = subprocess.Popen([sys.executable, str(script), str(lake)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    temporaries = list((lake / ".tmp").iterdir())
    assert len(temporaries) == 1 and temporaries[0].stat().st_size > 0
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL

    assert [p.name for p in table_files(lake, "episodes")] == ["part-000000-000009.parquet"]
    frame = pl.scan_parquet(lake / "episodes", hive_partitioning=True).collect()
    assert frame["episode"].to_list() == list(range(10))
    assert set(frame["update"].to_list()) == {200}
    count = duckdb.sql(
        f"SELECT count(*), min(n), max(episode) FROM read_parquet('{lake}/episodes/**/*.parquet', hive_partitioning=1)"
    ).fetchall()
    assert count == [(10, 4, 9)]
    assert remove_stale_temporaries(lake) == temporaries
    assert not temporaries[0].exists()


def test_polars_and_duckdb_read_hive_partitions(tmp_path):
    for update in (200, 400):
        write_table(tmp_path, EPISODES, {**CELL, "update": update}, "part-000000-000004.parquet", episodes_table(5))
    write_table(tmp_path, EPISODES, {**CELL, "arch": "mappo", "n": 8}, "part-000000-000002.parquet", episodes_table(3))
    frame = pl.scan_parquet(tmp_path / "episodes", hive_partitioning=True).collect()
    assert frame.height == 13
    assert frame.schema["n"].is_integer() and frame.schema["arch"] == pl.String
    by = dict(frame.group_by("arch").len().iter_rows())
    assert by == {"ppo": 10, "mappo": 3}
    rows = duckdb.sql(
        f"SELECT arch, n, update, count(*) FROM read_parquet('{tmp_path}/episodes/**/*.parquet', hive_partitioning=1) "
        "GROUP BY ALL ORDER BY ALL"
    ).fetchall()
    assert rows == [("mappo", 8, 200, 3), ("ppo", 4, 200, 5), ("ppo", 4, 400, 5)]


def test_a_write_clears_stale_temporaries_and_keeps_those_of_running_writers(tmp_path):
    from softarm.atomic import HOST, umask

    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    temp = tmp_path / ".tmp"
    temp.mkdir()
    dead = temp / f".part-0.parquet.{HOST}-{proc.pid}.k1llxd.tmp"
    running = temp / f".part-1.parquet.{HOST}-{os.getpid()}.wr1tes.tmp"
    elsewhere = temp / ".part-2.parquet.node17-4242.wr1tes.tmp"
    for path in (dead, running, elsewhere):
        path.write_bytes(b"partial")
    path = write_table(tmp_path, EPISODES, CELL, "part-3.parquet", episodes_table(2))
    assert sorted(temp.iterdir()) == sorted([running, elsewhere])
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask()
