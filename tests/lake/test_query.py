"""Queries over the lake: `lake sql` reads the lake and nothing else; user errors are one line."""

import hashlib

import numpy as np
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from softarm import cli
from softarm.lake.io import write_table
from softarm.lake.query import sql, table_files
from softarm.lake.schema import EPISODES, STEPS, TRAINING
from softarm.lake.summary import lake_summary, summarize
from softarm.stats import wilson_interval

CELL = {"arch": "ppo", "n": 4, "seed": 0, "scenario": "nominal", "update": 200}


def table_of(spec, count: int) -> pa.Table:
    """``count`` rows of ``spec``'s schema: 0..count-1 in the integer columns, 0.5 in the float ones."""
    columns = {}
    for field in spec.schema:
        if pa.types.is_boolean(field.type):
            columns[field.name] = pa.array([i % 2 == 0 for i in range(count)])
        elif pa.types.is_integer(field.type):
            columns[field.name] = pa.array(range(count), field.type)
        elif pa.types.is_list(field.type):
            columns[field.name] = pa.array([[0.5, 1.5]] * count, field.type)
        else:
            columns[field.name] = pa.array([0.5] * count, field.type)
    return pa.table(columns)


@pytest.fixture
def lake(tmp_path):
    root = tmp_path / "lake"
    write_table(root, EPISODES, CELL, "part-0.parquet", table_of(EPISODES, 5))
    write_table(root, EPISODES, {**CELL, "arch": "mappo", "n": 8}, "part-0.parquet", table_of(EPISODES, 3))
    write_table(root, STEPS, CELL, "part-0.parquet", table_of(STEPS, 4))
    write_table(root, TRAINING, {"arch": "ppo", "n": 4, "seed": 0}, "part-0.parquet", table_of(TRAINING, 6))
    return root


def softarm(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def snapshot(root) -> dict[str, str]:
    """Every file under ``root`` (hidden ones included) -> the hash of its bytes."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_sql_reads_the_three_tables_with_typed_partition_keys(lake):
    rows = sql(lake, "SELECT arch, n, update, count(*) AS c FROM episodes GROUP BY ALL ORDER BY ALL").rows()
    assert rows == [("mappo", 8, 200, 3), ("ppo", 4, 200, 5)]
    assert sql(lake, "SELECT count(*) AS c, sum(len(nodes)) AS k FROM steps WHERE n = 4").row(0) == (4, 8)
    assert sql(lake, "SELECT max(update) AS u, min(seed) AS s FROM training").row(0) == (5, 0)
    types = dict(sql(lake, "DESCRIBE episodes").select("column_name", "column_type").rows())
    assert (types["arch"], types["n"], types["update"]) == ("VARCHAR", "BIGINT", "BIGINT")


def test_sql_table_without_files_is_empty(tmp_path):
    root = tmp_path / "lake"
    write_table(root, EPISODES, CELL, "part-0.parquet", table_of(EPISODES, 2))
    assert sql(root, "SELECT count(*) AS c FROM training").item() == 0


ATTACKS = [
    "SELECT * FROM read_csv('/etc/passwd', header=false)",
    "SELECT * FROM read_text('/etc/hostname')",
    "SELECT * FROM glob('/etc/*')",
    "SELECT * FROM read_parquet('{outside}')",
    "SELECT * FROM '{outside}'",
    "SELECT * FROM read_parquet('{part}')",
    "COPY (SELECT 1 AS a) TO '{tmp}/written.csv'",
    "COPY (SELECT * FROM episodes LIMIT 1) TO '{part}' (FORMAT parquet)",
    "COPY episodes TO '{tmp}/dump' (FORMAT parquet, PARTITION_BY (arch))",
    "EXPORT DATABASE '{tmp}/export'",
    "ATTACH '{tmp}/new.duckdb' AS other",
    "INSTALL httpfs",
    "LOAD httpfs",
    "SET enable_external_access = true",
    "RESET enable_external_access",
    "SET lock_configuration = false",
    "SET python_enable_replacements = true",
    "SET enable_external_access = true; SELECT * FROM read_csv('/etc/passwd')",
]

# A value no temporary path can contain (pytest numbers its folders, so "42" once matched one).
SECRET = "exfiltrated-row-7f3c"


@pytest.mark.parametrize("attack", ATTACKS)
def test_sql_refuses_every_access_outside_the_lake(lake, tmp_path, capsys, attack):
    outside = tmp_path / "outside.parquet"
    pq.write_table(pa.table({"secret": [SECRET]}), outside)
    part = lake / "episodes/arch=ppo/n=4/seed=0/scenario=nominal/update=200/part-0.parquet"
    before = snapshot(tmp_path)
    query = attack.format(outside=outside, part=part, tmp=tmp_path)
    code, out, err = softarm(capsys, "lake", "sql", query, "--lake", str(lake))
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("softarm lake: error: SQL error:")
    assert snapshot(tmp_path) == before  # nothing written, replaced or created (the lake's temporaries included)
    assert SECRET not in err  # nothing of the file outside leaks into the message
    # The lake still reads as before.
    assert sql(lake, "SELECT count(*) AS c FROM episodes").item() == 8


def test_sql_on_a_missing_lake_names_it(tmp_path, capsys):
    code, out, err = softarm(capsys, "lake", "sql", "SELECT 1", "--lake", str(tmp_path / "nolake"))
    assert code == 2 and out == ""
    assert err.strip() == f"softarm lake: error: lake {tmp_path / 'nolake'} does not exist"


@pytest.mark.parametrize(
    ("where", "message"),
    [
        ("nosuchcol > 1", 'unable to find column "nosuchcol" (columns: episode,'),
        ("n = 'abc'", "cannot compare string with numeric type"),
        ("n IN (SELECT 1)", "subqueries are not supported"),
        ("n IN (SELECT * FROM read_csv('/etc/passwd'))", "subqueries are not supported"),
        ("arch = 'ppo'; DROP TABLE episodes", "invalid expression"),
        ("1 = 1) OR (1 = 1", "invalid expression"),
        ("episode_length + 1", "predicate must be of type `Boolean`"),
    ],
)
def test_summary_bad_where_is_one_line(lake, capsys, where, message):
    code, out, err = softarm(capsys, "lake", "summary", "--lake", str(lake), "--where", where)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("softarm lake: error: bad --where expression")
    assert message in err


def test_summary_where_and_by_filter_and_group(lake):
    summary = lake_summary(lake, "arch = 'ppo' AND n >= 4", by=("arch", "n"))
    assert summary.select("arch", "n", "episodes").rows() == [("ppo", 4, 5)]


def test_summary_rejects_an_unknown_by_key(lake, capsys):
    code, out, err = softarm(capsys, "lake", "summary", "--lake", str(lake), "--by", "arch,nn")
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and "--by: unknown column 'nn'" in err


FOREIGN = [
    (
        "episodes/arch=ppo/n=4/seed=0/scenario=nominal/update=200/part-9.parquet",
        "schema",
        "missing columns ['episode',",
    ),
    (
        "episodes/arch=ppo/n=4/seed=0/scenario=nominal/update=200/part-9.parquet",
        "garbage",
        "not a readable Parquet file",
    ),
    (
        "episodes/arch=ppo/n=4/part-9.parquet",
        "valid",
        "not in a partition arch=.../n=.../seed=.../scenario=.../update=...",
    ),
    (
        "episodes/arch=ppo/n=four/seed=0/scenario=nominal/update=200/part-9.parquet",
        "valid",
        "partition n=four is not an integer",
    ),
]


@pytest.mark.parametrize(("relative", "content", "message"), FOREIGN)
def test_a_foreign_file_in_the_lake_is_named(lake, capsys, relative, content, message):
    path = lake / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    if content == "schema":
        pq.write_table(pa.table({"x": [1]}), path)
    elif content == "garbage":
        path.write_bytes(b"not parquet at all")
    else:
        pq.write_table(table_of(EPISODES, 1), path)
    for argv in (["summary"], ["sql", "SELECT count(*) FROM episodes"]):
        code, out, err = softarm(capsys, "lake", *argv, "--lake", str(lake))
        assert code == 2 and out == ""
        assert len(err.splitlines()) == 1 and f"lake file {path}: " in err and message in err


def test_wilson_interval_and_summary():
    low, high = wilson_interval(np.array([0, 5, 10]), np.array([10, 10, 10]))
    assert low[0] == 0.0 and high[2] == 1.0
    assert low[1] == pytest.approx(0.2366, abs=1e-4) and high[1] == pytest.approx(0.7634, abs=1e-4)
    frame = pl.DataFrame(
        {
            "arch": ["a"] * 4,
            "episode": [0, 1, 2, 1],
            "eval_seed": [0] * 4,
            "success": [True, False, True, False],
            "final_distance": [0.01, 0.5, 0.02, 0.5],
            "episode_length": [100, 1000, 200, 1000],
            "mean_action_magnitude": [10.0, 20.0, 30.0, 20.0],
            "settling_time": [70, None, 170, None],
            "unstable": [False] * 4,
            "return": [1.0, -1.0, 2.0, -1.0],
        }
    )
    row = summarize(frame).row(0, named=True)
    assert row["episodes"] == 3  # episode 1 twice counts once
    assert row["success_rate"] == pytest.approx(2 / 3)
    assert row["final_distance_mean"] == pytest.approx(0.53 / 3)
    assert row["episode_length_sd"] == pytest.approx(np.std([100, 1000, 200], ddof=1))
    assert row["settling_time_mean"] == 120 and row["settled"] == 2
    assert row["action_magnitude_mean"] == 20.0


def test_summary_does_not_depend_on_how_the_rows_are_chunked():
    """A table written by a 1-core Slurm job equals the one a 2-core local run wrote: the
    summary's sums do not follow polars' chunks or threads (they did, in the last bits of sd)."""
    rng = np.random.default_rng(3)
    count = 5000
    frame = pl.DataFrame(
        {
            "arch": ["ppo"] * count,
            "n": [2] * count,
            "seed": rng.integers(0, 3, count),
            "scenario": ["nominal"] * count,
            "update": [10] * count,
            "deterministic": [False] * count,
            "eval_seed": [0] * count,
            "episode": np.arange(count),
            "success": rng.random(count) < 0.7,
            "final_distance": rng.random(count),
            "episode_length": rng.integers(1, 1000, count),
            "mean_action_magnitude": 30 * rng.random(count),
            "settling_time": rng.integers(0, 100, count),
            "unstable": np.zeros(count, dtype=bool),
            "return": rng.normal(size=count),
        }
    )
    chunked = pl.concat([frame.slice(i, 7) for i in range(0, count, 7)], rechunk=False)
    assert chunked.n_chunks() > 1
    for by in (("arch", "n", "scenario"), ("arch", "n", "seed", "scenario")):
        assert summarize(frame, by=by).equals(summarize(chunked, by=by))


def test_files_older_than_an_added_column_read_it_as_nulls(lake):
    """A lake written before ``saturation`` existed (the published ones) stays readable beside new files."""
    from softarm.report.data import read_table

    old = table_of(EPISODES, 2).drop_columns(["saturation"])
    directory = lake / EPISODES.partition_dir(**{**CELL, "seed": 1})
    directory.mkdir(parents=True)
    pq.write_table(old, directory / "part-0.parquet")
    frame = read_table(lake, "episodes")
    assert frame.height == 10
    assert frame.filter(pl.col("seed") == 1)["saturation"].null_count() == 2
    assert frame.filter(pl.col("seed") == 0)["saturation"].to_list() == [0.5] * 8
    counted = sql(lake, "SELECT count(saturation) AS k, count(*) AS total FROM episodes")
    assert counted.row(0) == (8, 10)
    pq.write_table(old.drop_columns(["return"]), directory / "part-0.parquet")  # a column that is not optional
    with pytest.raises(ValueError, match="missing columns \\['return'\\]"):
        table_files(lake, "episodes")


def _plant_hidden(prefix):
    def plant(lake, tmp_path):
        path = lake / EPISODES.partition_dir(**CELL) / f"{prefix}x.parquet"
        pq.write_table(table_of(EPISODES, 4), path)
        return path

    return plant


def _plant_linked_folder(lake, tmp_path):
    """A second partition that is a link to the first: a glob of the folder would read it twice."""
    target = lake / EPISODES.partition_dir(**CELL)
    link = target.parent / "update=300"
    link.symlink_to(target, target_is_directory=True)
    return link


def _plant_linked_part_outside(lake, tmp_path):
    outside = tmp_path / "outside.parquet"
    pq.write_table(table_of(EPISODES, 4), outside)
    link = lake / EPISODES.partition_dir(**CELL) / "part-1.parquet"
    link.symlink_to(outside)
    return link


@pytest.mark.parametrize(
    ("plant", "message"),
    [
        (_plant_hidden("."), "a hidden part file"),
        (_plant_hidden("_"), "a hidden part file"),
        (_plant_linked_folder, "a symbolic link"),
        (_plant_linked_part_outside, "a symbolic link"),
    ],
    ids=["dot", "underscore", "linked-folder", "linked-part-outside"],
)
def test_every_reader_reads_the_checked_files_and_refuses_the_rest(lake, tmp_path, capsys, plant, message):
    """What a reader counts is what ``table_files`` checked: a file it skips, a glob of the folder
    would count (a random policy at 0 % success read as 50 %)."""
    from softarm.lake.query import scan
    from softarm.report.data import read_table

    path = plant(lake, tmp_path)
    expected = f"lake file {path}: {message}"
    for read in (table_files, scan, read_table):
        with pytest.raises(ValueError) as err:
            read(lake, "episodes")
        assert str(err.value).startswith(expected) and "\n" not in str(err.value)
    for argv in (["summary"], ["sql", "SELECT count(*) FROM episodes"]):
        code, out, err = softarm(capsys, "lake", *argv, "--lake", str(lake))
        assert code == 2 and out == "" and len(err.splitlines()) == 1
        assert err.startswith(f"softarm lake: error: {expected}")


def test_readers_ignore_files_that_are_not_part_files_and_folders_above_the_lake(tmp_path):
    """Snakemake's ``.snakemake_timestamp`` in a partition is no part file; a ``key=value`` folder
    above the lake is no partition."""
    from softarm.lake.query import scan

    lake = tmp_path / "run=1" / "lake"
    write_table(lake, EPISODES, CELL, "part-0.parquet", table_of(EPISODES, 5))
    (lake / EPISODES.partition_dir(**CELL) / ".snakemake_timestamp").write_text("")
    (lake / "episodes" / "README.txt").write_text("notes")
    frame = scan(lake, "episodes").collect()
    assert frame.height == 5 and frame.columns[-5:] == list(CELL)
    assert frame.select(*CELL).unique().rows() == [tuple(CELL.values())]
    assert sql(lake, "SELECT count(*) FROM episodes").item() == 5
