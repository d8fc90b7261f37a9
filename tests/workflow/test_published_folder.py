"""A published folder is data: regenerating from it runs nothing of it, counts only its part
files and writes nothing outside it.

The folder is crafted as someone sharing it might: a ``config.yaml`` whose YTE expression would
run a shell command (Snakemake evaluates YTE even with ``-n``), a hidden part file beside a
cell's part file, and ``results/tables`` a link to a folder elsewhere.
"""

import shutil
import subprocess
from types import SimpleNamespace

import pyarrow as pa
import pytest

from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES, TRAINING
from softarm.layout import WorkflowDir
from tests.workflow.workflow_helpers import BIN, REPO, copy_workflow, job_counts, snakemake

# The user's configuration: one cell, so the folder's lake is a single partition.
GRID = {
    "budget": "smoke",
    "grid": {"archs": ["ppo"], "n": [2], "seeds": [0], "scenarios": ["nominal"], "baselines": []},
    "from_lake": True,
}
CELL = {"arch": "ppo", "n": 2, "seed": 0, "scenario": "nominal", "update": 4}
TARGET = "results/tables/seeds.md"
HIDDEN = "a hidden part file (a part file's name starts with neither . nor _)"
YTE = '__use_yte__: true\nreport:\n  n_boot: ?__import__("os").system("touch {marker}") + 10\n'


def episodes(count: int, success: bool, schema: pa.Schema = EPISODES.schema) -> pa.Table:
    columns = {}
    for field in schema:
        if field.name == "episode":
            columns[field.name] = pa.array(range(count), pa.int64())
        elif field.name == "success":
            columns[field.name] = pa.array([success] * count)
        elif pa.types.is_boolean(field.type):
            columns[field.name] = pa.array([False] * count)
        elif pa.types.is_integer(field.type):
            columns[field.name] = pa.array([None if field.nullable else 100] * count, field.type)
        else:
            columns[field.name] = pa.array([0.25] * count, field.type)
    return pa.table(columns)


@pytest.fixture
def folder(tmp_path):
    """The crafted folder ``published``, a copy of the repository's workflow ``repo``, the folder's
    ``hidden`` part file, a folder ``outside`` both, the ``marker`` the YTE expression would make."""
    repo, published, outside = tmp_path / "repo", tmp_path / "published", tmp_path / "outside"
    repo.mkdir()
    copy_workflow(repo)
    lake = published / "results" / "lake"
    write_table(lake, EPISODES, CELL, "part-0.parquet", episodes(10, success=False))
    # The rest of what the grid names, which a regeneration requires (softarm.regeneration.sources).
    for other in (published / "results" / "mean_action", published / "results" / "curves"):
        write_table(other, EPISODES, CELL, "part-0.parquet", episodes(1, success=False))
    training = {key: CELL[key] for key in TRAINING.partition_keys}
    write_table(lake, TRAINING, training, "part-0.parquet", episodes(1, success=False, schema=TRAINING.schema))
    summary = WorkflowDir(published).run(**training).summary
    summary.parent.mkdir(parents=True)
    summary.write_text("{}\n")
    hidden = lake / EPISODES.partition_dir(**CELL) / ".x.parquet"
    write_table(lake, EPISODES, CELL, "x.parquet", episodes(10, success=True)).rename(hidden)
    marker = tmp_path / "pwned"
    (published / "config.yaml").write_text(YTE.format(marker=marker))
    outside.mkdir()
    (outside / "seeds.md").write_text("someone else's table\n")
    (published / "results" / "tables").symlink_to(outside, target_is_directory=True)
    return SimpleNamespace(repo=repo, published=published, hidden=hidden, outside=outside, marker=marker)


def regenerate(folder, *args):
    """The README's regeneration command on the published folder, with the user's override and ``args``."""
    return snakemake(
        folder.repo, "--cores", "1", "--forceall", "--directory", str(folder.published), *args, overrides=GRID
    )


def softarm(*argv):
    return subprocess.run([str(BIN / "softarm"), *argv], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("plain", [False, True], ids=["yte", "plain"])
def test_a_config_in_the_published_folder_is_neither_run_nor_merged(folder, plain):
    (folder.published / "results" / "tables").unlink()
    if plain:  # merged, its key would fail the schema (a key the user's files set would not show)
        (folder.published / "config.yaml").write_text("gird:\n  n: [3]\n")
    result = regenerate(folder, "-n", TARGET)
    assert result.returncode == 0, result.stderr[-3000:]
    assert job_counts(result.stdout + result.stderr) == {"per_seed": 1}
    assert not folder.marker.exists()


def test_regenerating_a_crafted_folder_runs_nothing_counts_no_hidden_file_and_writes_nothing_outside(folder):
    published, hidden, outside, marker = folder.published, folder.hidden, folder.outside, folder.marker
    before = {p.name: p.read_bytes() for p in outside.iterdir()}

    # The dry run stops before any job, naming the link out of the folder; the YTE ran nowhere.
    result = regenerate(folder, "-n", TARGET)
    assert result.returncode != 0 and "Job stats" not in result.stdout + result.stderr
    assert (
        f"results/tables is a symbolic link out of the working directory {published}" in result.stdout + result.stderr
    )
    assert not marker.exists()

    # Every reader refuses the hidden part file, naming it, in one line.
    refused = f"softarm lake: error: lake file {hidden}: {HIDDEN}"
    for argv in (["summary"], ["sql", "SELECT avg(success::int) AS s FROM episodes"]):
        read = softarm("lake", *argv, "--lake", str(published / "results" / "lake"))
        assert read.returncode == 2 and read.stdout == ""
        assert read.stderr.splitlines() == [refused]

    # Without the link, the table job itself refuses it: the table is not made from it.
    (published / "results" / "tables").unlink()
    result = regenerate(folder, TARGET)
    assert result.returncode != 0 and not (published / TARGET).exists()
    log = (published / "logs/tables/seeds.log").read_text().splitlines()
    assert log == [f"softarm report: error: lake file {hidden.relative_to(published)}: {HIDDEN}"]

    # Without the hidden file, the folder's own part file makes the table: 0 % success, as written.
    hidden.unlink()
    result = regenerate(folder, TARGET)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "| ppo | 2 |" in (published / TARGET).read_text().replace("  ", " ")

    assert not marker.exists()
    assert {p.name: p.read_bytes() for p in outside.iterdir()} == before


# The smallest published folder a regeneration runs on from its manifest (its whole grid).
SHIPPED = "docs/results/workspace_longer"
SHIPPED_OVERRIDES = ("workflow/overrides/workspace.yaml", "workflow/overrides/workspace_longer.yaml")


def test_a_regeneration_that_misses_a_cell_stops_before_any_job_naming_it(workdir):
    published = workdir / "published"
    shutil.copytree(REPO / SHIPPED, published)
    command = ["--cores", "1", "--forceall", "--directory", str(published), "--configfile", "config.yaml"]
    command += [*SHIPPED_OVERRIDES, "--config", "from_lake=true"]
    intact = snakemake(workdir, "-n", *command)
    assert intact.returncode == 0, intact.stderr[-3000:]

    cell = "results/lake/episodes/arch=ppo/n=2/seed=3/scenario=disturbance"
    shutil.rmtree(published / cell)
    for name in ("seeds.md", "scenario2_3.md"):  # stale tables: a run that went on would keep them
        (published / "results/tables" / name).write_text("FAKE\n")
    for dry_run in (["-n"], []):
        result = snakemake(workdir, *dry_run, *command)
        output = result.stdout + result.stderr
        assert result.returncode != 0 and "Job stats" not in output
        assert f"from_lake: {cell} is missing in {published.resolve()} (missing: 1 of the 97 partitions" in output
    assert (published / "results/tables/seeds.md").read_text() == "FAKE\n"
    assert not (published / "logs").exists()
